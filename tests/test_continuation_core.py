"""Pseudo-arclength core against closed forms: circles, folds, pitchforks,
transcritical crossings, window exits, domain edges and the stop vocabulary."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given
from hypothesis import settings as hsettings
from hypothesis import strategies as st

from tippe_bif.numerics import (
    STOP_REASONS,
    Branch,
    ContinuationProblem,
    ContinuationSettings,
    StopReason,
    continue_branch,
)

Z = ca.SX.sym("z", 2)
X, L = Z[0], Z[1]


def fun(expr, sym=Z):
    return ca.Function("F", [sym], [expr])


CIRCLE = fun(X**2 + L**2 - 1)


def max_residual(F, branch):
    return max(float(np.max(np.abs(np.asarray(F(p)).ravel()))) for p in branch.x)


def assert_consistent(branch: Branch, F):
    m = len(branch)
    assert branch.x.shape[0] == branch.tangent.shape[0] == m
    assert branch.newton_iterations.shape == (m,) and branch.step_sizes.shape == (m,)
    for v in branch.test_values.values():
        assert v.shape == (m,)
    assert np.all(np.isfinite(branch.x)) and np.all(np.isfinite(branch.tangent))
    np.testing.assert_allclose(np.linalg.norm(branch.tangent, axis=1), 1.0, atol=1e-12)
    assert max_residual(F, branch) <= 1e-10
    assert all(r in STOP_REASONS for r in branch.stop_reasons)
    for sp in branch.special_points:
        np.testing.assert_array_equal(branch.x[sp.index], sp.x)


# -- closed loops --------------------------------------------------------------


def test_circle_closes_exactly_without_special_points():
    br = continue_branch(CIRCLE, [0.6, 0.8])
    assert_consistent(br, CIRCLE)
    assert br.closed and br.stop_reasons == [StopReason.CLOSED_LOOP]
    np.testing.assert_array_equal(br.x[0], br.x[-1])
    assert br.special_points == []  # BP test on, no LP requested: nothing to report
    # the loop goes round once: total turning of the tangent is 2*pi
    ang = np.unwrap(np.arctan2(br.tangent[:, 1], br.tangent[:, 0]))
    assert abs(abs(ang[-1] - ang[0]) - 2 * np.pi) < 1e-9


@pytest.mark.parametrize("pidx, expected", [(0, [(1.0, 0.0), (-1.0, 0.0)]), (1, [(0.0, 1.0), (0.0, -1.0)])])
def test_circle_folds_located(pidx, expected):
    # LP w.r.t. coordinate i: t_i = 0, i.e. the curve turns back in x_i: x_i = +-1.
    br = continue_branch(ContinuationProblem(CIRCLE, parameter_index=pidx), [0.6, 0.8])
    assert_consistent(br, CIRCLE)
    lps = br.special("LP")
    assert len(lps) == 2 and br.labels == ["LP", "LP"]
    for target in expected:
        d = min(np.linalg.norm(sp.x - np.array(target)) for sp in lps)
        assert d <= 1e-9
    for sp in lps:
        assert abs(sp.test_value) <= 1e-9
        assert br.newton_iterations[sp.index] >= 1


def test_circle_started_on_a_fold_reports_it_once():
    # t_x is exactly 0 at the start (1, 0): the zero sits on the seam of the loop.
    br = continue_branch(ContinuationProblem(CIRCLE, parameter_index=0), [1.0, 0.0])
    lps = br.special("LP")
    assert len(lps) == 2
    assert sorted(round(sp.x[0]) for sp in lps) == [-1, 1]
    assert min(np.linalg.norm(sp.x - [-1, 0]) for sp in lps) <= 1e-9


def test_loop_in_three_dimensions():
    z3 = ca.SX.sym("z", 3)
    F = fun(ca.vertcat(z3[0] ** 2 + z3[1] ** 2 - 1, z3[2] - z3[0]), z3)
    br = continue_branch(ContinuationProblem(F, parameter_index=2), [0.0, 1.0, 0.0])
    assert_consistent(br, F)
    assert br.closed
    lps = br.special("LP")
    assert len(lps) == 2
    for target in ([1, 0, 1], [-1, 0, -1]):
        assert min(np.linalg.norm(sp.x - target) for sp in lps) <= 1e-9


@hsettings(max_examples=12, deadline=None)
@given(cx=st.floats(-3, 3), cy=st.floats(-3, 3), r=st.floats(0.05, 5.0), phi=st.floats(0, 6.283))
def test_random_circles(cx, cy, r, phi):
    F = fun((X - cx) ** 2 + (L - cy) ** 2 - r**2)
    s = ContinuationSettings(initial_step=0.05 * r, max_step=0.2 * r, min_step=1e-8 * r)
    br = continue_branch(ContinuationProblem(F, parameter_index=1), [cx + r * np.cos(phi), cy + r * np.sin(phi)], s)
    assert br.closed and br.stop_reasons == [StopReason.CLOSED_LOOP]
    assert max_residual(F, br) <= 1e-10
    lps = br.special("LP")
    assert len(lps) == 2
    for target in ([cx, cy + r], [cx, cy - r]):
        assert min(np.linalg.norm(sp.x - target) for sp in lps) <= 1e-9 * max(1.0, r)


# -- folds and branch points ----------------------------------------------------


def test_fold_of_quadratic():
    F = fun(X**2 - L)
    s = ContinuationSettings(max_points=60)
    br = continue_branch(ContinuationProblem(F, parameter_index=1), [1.0, 1.0], s, both_directions=True)
    assert_consistent(br, F)
    assert br.stop_reasons == [StopReason.MAX_POINTS, StopReason.MAX_POINTS]
    (lp,) = br.special("LP")
    assert np.linalg.norm(lp.x) <= 1e-9
    # branch is ordered through the fold: x increases monotonically along it
    assert np.all(np.diff(br.x[:, 0]) < 0) or np.all(np.diff(br.x[:, 0]) > 0)
    assert [sp.label for sp in br.special_points] == ["EP", "LP", "EP"]


def test_pitchfork_trivial_branch_bp():
    F = fun(X * (L - X**2))
    p = ContinuationProblem(F, parameter_index=1, bounds=([-2, -1], [2, 1]))
    br = continue_branch(p, [0.0, -0.5])
    assert_consistent(br, F)
    (bp,) = br.special("BP")
    assert np.linalg.norm(bp.x) <= 1e-9
    assert br.special("LP") == []
    assert br.stop_reasons == [StopReason.LEFT_WINDOW]
    np.testing.assert_allclose(br.x[-1], [0.0, 1.0], atol=1e-14)


@pytest.mark.parametrize("max_step", [0.1, 0.05, 0.013])
def test_pitchfork_nontrivial_branch_bp_and_lp_coincide(max_step):
    # At the tip of lambda = x^2 the fold and the branch point coincide, J = 0 there.
    F = fun(X * (L - X**2))
    p = ContinuationProblem(F, parameter_index=1, bounds=([-2, -1], [2, 1]))
    br = continue_branch(p, [1.0, 1.0], ContinuationSettings(max_step=max_step), both_directions=True)
    assert_consistent(br, F)
    (bp,) = br.special("BP")
    (lp,) = br.special("LP")
    assert np.linalg.norm(bp.x) <= 1e-9 and np.linalg.norm(lp.x) <= 1e-9
    assert bp.index == lp.index  # coinciding zeros share one inserted point


@pytest.mark.parametrize("start", [[1.0, 0.3], [1.0, -0.05]])
def test_two_transcritical_crossings_at_a_small_angle(start):
    # y = 0.1 x + 0.2 x^2 and y = -0.05 x cross at x = 0 and x = -0.75 at about 0.15 rad:
    # the tracer must neither jump between the curves nor lose either crossing.
    F = fun((L - 0.1 * X - 0.2 * X**2) * (L + 0.05 * X))
    br = continue_branch(ContinuationProblem(F, bounds=([-2, -2], [2, 2])), start, both_directions=True)
    assert_consistent(br, F)
    bps = br.special("BP")
    assert len(bps) == 2
    for target in ([0.0, 0.0], [-0.75, 0.0375]):
        assert min(np.linalg.norm(sp.x - target) for sp in bps) <= 1e-9
    # stayed on the curve it started on
    on_parabola = abs(start[1] - 0.1 * start[0] - 0.2 * start[0] ** 2) < 1e-12
    resid = br.x[:, 1] - 0.1 * br.x[:, 0] - 0.2 * br.x[:, 0] ** 2 if on_parabola else br.x[:, 1] + 0.05 * br.x[:, 0]
    assert np.max(np.abs(resid)) <= 1e-10


def test_perpendicular_crossing_with_vanishing_gradient():
    # x = 0.3 y^2 and y = x - sin x cross at the origin, where grad F = 0.
    F = fun((X - 0.3 * L**2) * (L - X + ca.sin(X)))
    for start in ([0.3, 1.0], [1.0, 1.0 - np.sin(1.0)]):
        br = continue_branch(ContinuationProblem(F, bounds=([-2, -2], [2, 2])), start, both_directions=True)
        assert_consistent(br, F)
        (bp,) = br.special("BP")
        assert np.linalg.norm(bp.x) <= 1e-9


def test_user_test_functions():
    g = fun(X - 0.3)
    p = ContinuationProblem(CIRCLE, [("UZ", g), ("HB", lambda x: x[1] - 0.5)])
    br = continue_branch(p, [1.0, 0.0])
    assert_consistent(br, CIRCLE)
    uz = br.special("UZ")
    assert len(uz) == 2
    for target in ([0.3, np.sqrt(0.91)], [0.3, -np.sqrt(0.91)]):
        assert min(np.linalg.norm(sp.x - target) for sp in uz) <= 1e-9
    hb = br.special("HB")
    assert len(hb) == 2
    for target in ([np.sqrt(0.75), 0.5], [-np.sqrt(0.75), 0.5]):
        assert min(np.linalg.norm(sp.x - target) for sp in hb) <= 1e-9
    assert set(br.test_values) == {"BP", "UZ", "HB"}
    with pytest.raises(ValueError):
        ContinuationProblem(CIRCLE, {"LP": g})


# -- ends of branches -------------------------------------------------------------


def test_window_exit_ends_on_the_boundary():
    p = ContinuationProblem(CIRCLE, bounds=([-2.0, -2.0], [0.5, 2.0]))
    br = continue_branch(p, [0.0, 1.0], both_directions=True)
    assert_consistent(br, CIRCLE)
    assert br.stop_reasons == [StopReason.LEFT_WINDOW, StopReason.LEFT_WINDOW]
    eps = br.special("EP")
    assert [sp.index for sp in eps] == [0, len(br) - 1]
    ends = sorted(tuple(sp.x) for sp in eps)
    np.testing.assert_array_equal([e[0] for e in ends], [0.5, 0.5])  # exactly on x = 0.5
    np.testing.assert_allclose([e[1] for e in ends], [-np.sqrt(0.75), np.sqrt(0.75)], atol=1e-12)
    assert np.all(br.x[:, 0] <= 0.5)


def test_a_zero_at_the_branch_end_labels_the_end_point_without_a_copy():
    """A test function vanishing within roundoff of where the branch leaves the window: the located zero is the end
    point itself, so the end point carries the label and no duplicate point is inserted next to it."""
    line = fun(L - X)
    g = fun(X - (0.5 - 1e-14))
    p = ContinuationProblem(line, [("UZ", g)], bounds=([-2.0, -2.0], [0.5, 2.0]))
    br = continue_branch(p, [0.0, 0.0], direction=[1.0, 1.0])
    assert_consistent(br, line)
    assert br.x[-1, 0] == 0.5
    assert np.min(np.linalg.norm(np.diff(br.x, axis=0), axis=1)) > 1e-9
    (uz,) = br.special("UZ")
    assert uz.index == len(br) - 1


def test_reached_target():
    br = continue_branch(ContinuationProblem(CIRCLE, parameter_index=1), [1.0, 0.0], target=(1, 0.5))
    assert br.stop_reasons == [StopReason.REACHED_TARGET]
    assert br.x[-1, 1] == 0.5
    assert abs(br.x[-1, 0] - np.sqrt(0.75)) <= 1e-12


def test_nan_domain_edge():
    # sqrt(1 - x^2) = lambda: upper half circle; F is NaN for |x| > 1.
    F = fun(ca.sqrt(1 - X**2) - L)
    br = continue_branch(F, [0.0, 1.0], both_directions=True)
    assert_consistent(br, F)
    assert br.stop_reasons == [StopReason.LEFT_DOMAIN, StopReason.LEFT_DOMAIN]
    assert np.all(np.abs(br.x[:, 0]) <= 1.0)
    np.testing.assert_allclose(np.abs(br.x[[0, -1], 0]), 1.0, atol=1e-8)
    assert all(sp.note.startswith(StopReason.LEFT_DOMAIN) for sp in br.special("EP"))


def test_domain_predicate():
    p = ContinuationProblem(CIRCLE, domain=lambda x: x[0] < 0.5)
    br = continue_branch(p, [0.0, 1.0], both_directions=True)
    assert br.stop_reasons == [StopReason.LEFT_DOMAIN, StopReason.LEFT_DOMAIN]
    assert np.all(br.x[:, 0] < 0.5)
    np.testing.assert_allclose(br.x[[0, -1], 0], 0.5, atol=1e-6)


def test_max_points():
    br = continue_branch(CIRCLE, [1.0, 0.0], ContinuationSettings(max_points=10))
    assert len(br) == 10 and br.stop_reasons == [StopReason.MAX_POINTS]


def test_step_below_minimum():
    # circle of radius 0.01 but steps of at least 0.05: no hyperplane that far meets it.
    F = fun(X**2 + L**2 - 1e-4)
    s = ContinuationSettings(initial_step=0.2, min_step=0.05, max_step=0.5)
    br = continue_branch(F, [0.01, 0.0], s)
    assert br.stop_reasons == [StopReason.STEP_BELOW_MIN]
    assert len(br) == 1 and br.special("EP")[0].index == 0


def test_singular_start():
    br = continue_branch(fun(X * L), [0.0, 0.0], both_directions=True)
    assert br.stop_reasons == [StopReason.SINGULAR, StopReason.SINGULAR]
    assert len(br) == 1


def test_start_is_corrected_and_validated():
    br = continue_branch(CIRCLE, [1.1, 0.1])
    assert abs(np.hypot(*br.x[0]) - 1.0) <= 1e-12
    with pytest.raises(ValueError):
        continue_branch(ContinuationProblem(CIRCLE, bounds=([0, 0], [0.5, 0.5])), [1.0, 0.0])
    with pytest.raises(ValueError):
        continue_branch(fun(ca.sqrt(X) - L), [-1.0, 0.0])


def test_direction_and_scale():
    p = ContinuationProblem(CIRCLE, parameter_index=1)
    up = continue_branch(p, [1.0, 0.0], ContinuationSettings(max_points=5))
    down = continue_branch(p, [1.0, 0.0], ContinuationSettings(max_points=5), direction=-1)
    assert up.x[1, 1] > 0 > down.x[1, 1]
    vec = continue_branch(p, [1.0, 0.0], ContinuationSettings(max_points=5), direction=[0.0, -1.0])
    np.testing.assert_array_equal(vec.x, down.x)
    # anisotropic ellipse traced in scaled coordinates
    F = fun((X / 1000.0) ** 2 + (L / 0.001) ** 2 - 1)
    br = continue_branch(ContinuationProblem(F, scale=[1000.0, 0.001]), [1000.0, 0.0])
    assert br.closed and max_residual(F, br) <= 1e-10 and 40 < len(br) < 200


def test_deterministic():
    p = ContinuationProblem(
        fun((L - 0.1 * X - 0.2 * X**2) * (L + 0.05 * X)), parameter_index=1, bounds=([-2, -2], [2, 2])
    )
    a = continue_branch(p, [1.0, 0.3], both_directions=True)
    b = continue_branch(p, [1.0, 0.3], both_directions=True)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.tangent, b.tangent)
    np.testing.assert_array_equal(a.step_sizes, b.step_sizes)
    assert a.labels == b.labels and a.stop_reasons == b.stop_reasons


def test_both_directions_on_a_loop_and_start_on_the_boundary():
    br = continue_branch(CIRCLE, [0.6, 0.8], both_directions=True)
    assert br.closed and br.stop_reasons == [StopReason.CLOSED_LOOP]
    # starting on the window edge: one half leaves at once, the branch is not duplicated
    p = ContinuationProblem(CIRCLE, bounds=([-2.0, -2.0], [0.5, 2.0]))
    br = continue_branch(p, [0.5, np.sqrt(0.75)], both_directions=True)
    assert br.stop_reasons == [StopReason.LEFT_WINDOW, StopReason.LEFT_WINDOW]
    assert np.all(np.linalg.norm(np.diff(br.x, axis=0), axis=1) > 0)
    np.testing.assert_allclose(np.abs(br.x[[0, -1], 1]), np.sqrt(0.75), atol=1e-12)
    assert np.all(br.x[:, 0] <= 0.5)


def test_hold_keeps_a_start_point_on_the_bound_inside_the_window():
    """A rough start point on the window's edge: the min-norm corrector moves it off the edge (outside), the
    corrector with that coordinate held keeps it exactly there, on the curve (the circle's closed form)."""
    F = fun(X**2 + L**2 - 1)
    problem = ContinuationProblem(F, parameter_index=1, bounds=([-2.0, 0.5], [2.0, 2.0]))
    x0 = [0.9, 0.5]  # on the bound L = 0.5, off the circle (the point of the circle there has x = sqrt(0.75))
    with pytest.raises(ValueError, match="outside the window"):
        continue_branch(problem, x0)
    br = continue_branch(problem, x0, hold=1)
    assert br.x[0, 1] == 0.5
    assert br.x[0, 0] == pytest.approx(np.sqrt(0.75), abs=1e-12)
    assert max_residual(F, br) <= 1e-12
    with pytest.raises(ValueError, match="hold index"):
        continue_branch(problem, x0, hold=2)
