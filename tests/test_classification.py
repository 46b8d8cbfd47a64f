"""classify: the (alpha, lam) classification against closed forms, the linearised full equations, an independent
forecast and full simulations.  Closed forms as in tests/test_parameter_space.py (derived in docs/theory.md)."""

import numpy as np
import pytest
from hypothesis import assume, example, given
from hypothesis import settings as hsettings
from hypothesis import strategies as st

import tippe_bif as tb
from rolling_closed_forms import L_inverted, L_upright, closed_fold
from tippe_bif.analysis.outcome import classify as theta_class
from tippe_bif.analysis.outcome import predicted_final
from tippe_bif.analysis.vertical import vertical_thresholds


def expected_group(lam, alpha):
    if lam >= 1 / (1 - alpha):
        return "I"
    return "II" if lam > 1 / (1 + alpha) else "III"


@hsettings(max_examples=25, deadline=None)
@example(alpha=0.31640625, lam=0.759765625)  # next to the border lam = 1/(1 + alpha): L_inverted at W = 79
@given(alpha=st.floats(0.01, 0.5), lam=st.floats(0.6, 1.6))
def test_classification_matches_closed_forms(alpha, lam):
    # next to a group border L_upright / L_inverted are ill-conditioned (relative rounding ~ 1e-16 / distance, in the
    # closed form as in the code), and within 1e-11 the vertical state is met beyond W = 1e6, where classify stops
    assume(min(abs(lam - 1 / (1 - alpha)), abs(lam - 1 / (1 + alpha))) > 1e-6)
    # a fold closer than ~1e-8 in cos Theta to a vertical state is below classify's END_OFFSET = 1e-4 rad
    if lam > 1 / (1 - alpha**2):
        x_fold = (lam * alpha - np.sqrt((lam * (1 - alpha**2) - 1) / 3)) / (lam - 1)
        assume(abs(abs(x_fold) - 1) > 1e-7)
    c = tb.classify("viscous", lam=lam, alpha=alpha)
    assert c.ueda_group == expected_group(lam, alpha)
    if lam < 1 / (1 - alpha):
        assert c.L_upright == pytest.approx(L_upright(lam, alpha), rel=1e-9)
    else:
        assert c.L_upright is None
    if lam > 1 / (1 + alpha):
        assert c.L_inverted == pytest.approx(L_inverted(lam, alpha), rel=1e-9)
    else:
        assert c.L_inverted is None
    has_fold = lam > 1 / (1 - alpha**2) and -1 < np.cos(closed_fold(lam, alpha)[1]) < 1
    assert (c.tilted_family == "one fold") == has_fold
    if has_fold:
        W, th, L = closed_fold(lam, alpha)
        assert (c.fold.L, c.fold.W, c.fold.theta) == pytest.approx((L, W, th), rel=1e-7)
    else:
        assert c.fold is None
    if c.ueda_group == "III":
        assert c.hanging_angle == pytest.approx(np.arccos(-lam * alpha / (1 - lam)), abs=1e-9)
    else:
        assert c.hanging_angle is None


@pytest.mark.parametrize("lam, alpha", [(1.1, 0.2), (0.9, 0.2), (1.0, 0.05)])
def test_thresholds_are_those_of_the_linearised_full_equations(lam, alpha):
    """L_upright / L_inverted from the averaged family against the spin thresholds of the linearised Newton-Euler
    equations, converted by L = lam n (1 -+ alpha)."""
    c = tb.classify("dry", lam=lam, alpha=alpha)
    th = vertical_thresholds("viscous", lam=lam, alpha=alpha)
    assert c.L_upright == pytest.approx(lam * th["upright"] * (1 - alpha), rel=1e-8)
    assert c.L_inverted == pytest.approx(lam * th["inverted"] * (1 + alpha), rel=1e-8)


def test_small_alpha_has_an_all_unstable_family():
    """Below alpha ~ 0.072 the fold leaves the family through the inverted state and comes back (two LP-BP points
    on Theta = pi, roots of 3 (1+alpha)^2 lam^2 - (6 (1+alpha) + 1 - alpha^2) lam + 4 = 0): between them every
    rolling precession is unstable.  At alpha = 0.2 there is no such lam."""
    alpha = 0.05
    a = 1 + alpha
    roots = np.sort(np.roots([3 * a**2, -(6 * a + 1 - alpha**2), 4]).real)
    mid = roots.mean()
    assert tb.classify("viscous", lam=mid, alpha=alpha).tilted_family == "all unstable"
    for lam in (roots[0] - 0.003, roots[1] + 0.01):
        assert tb.classify("viscous", lam=lam, alpha=alpha).tilted_family == "one fold"
    assert all(tb.classify("viscous", lam=lam).tilted_family != "all unstable" for lam in (1.1, 1.2, 1.3, 1.6))


def test_viscous_and_dry_share_it_and_contensou_says_what_applies():
    v, d = tb.classify("viscous", lam=1.1), tb.classify("dry", lam=1.1)
    assert (v.ueda_group, v.tilted_family, v.L_upright, v.L_inverted, v.fold) == (
        d.ueda_group, d.tilted_family, d.L_upright, d.L_inverted, d.fold,
    )  # fmt: skip
    c = tb.classify("contensou", lam=1.1, eps=0.05)
    assert c.ueda_group == "II" and c.tilted_family is None and "no rolling precessions" in c.note
    assert c.L_upright == pytest.approx(v.L_upright, rel=0.05)  # eps-dependent thresholds, close to viscous
    with pytest.raises(ValueError, match="drains Jellett"):
        c.end_state(3.0)
    assert "group II" in repr(v) and len(repr(v)) < 250


@pytest.mark.parametrize("alpha", [0.2, 0.08])
def test_end_state_agrees_with_the_least_energy_forecast(alpha):
    """end_state follows the level curve of L; predicted_final (analysis.outcome) takes the admissible state of
    least energy from closed forms: two independent constructions of the same forecast."""
    for lam in (0.6, 0.9, 1.1, 1.2, 1.5):
        c = tb.classify("viscous", lam=lam, alpha=alpha)
        for spin in np.linspace(1.0, 10.0, 7):
            state, theta = c.end_state(spin, 0.05)
            f = predicted_final("viscous", lam=lam, spin=spin, tilt=0.05, alpha=alpha)
            assert theta_class(theta) == f.final
            assert theta == pytest.approx(f.theta, abs=1e-8)


@pytest.mark.parametrize(
    "lam, alpha, spin, group",
    [
        (1.5, 0.2, 5.0, "I"),
        (1.1, 0.2, 5.0, "II"),
        (1.1, 0.2, 3.0, "II"),
        (0.6, 0.2, 5.0, "III"),
        (0.95, 0.05, 4.0, "III"),  # small alpha: hangs at the family's tilt
        pytest.param(1.03, 0.05, 8.0, "II", marks=pytest.mark.slow),  # small alpha, no stable rolling precession
    ],
)
def test_end_state_against_the_full_motion(lam, alpha, spin, group):
    """A few tops of each group launched at tilt 0.05 and integrated with the full Newton-Euler equations
    (viscous friction, eps = 0.1) until they settle."""
    c = tb.classify("viscous", lam=lam, alpha=alpha)
    assert c.ueda_group == group
    state, theta = c.end_state(spin, 0.05)
    o = tb.outcome("viscous", lam=lam, spin=spin, alpha=alpha, eps=0.1)
    assert o.final == theta_class(theta)
    if state == "tilted":
        assert o.theta_final == pytest.approx(theta, abs=0.01)
