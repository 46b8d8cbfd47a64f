"""Implicit-curve discovery in a window, against curves known in closed form."""

import casadi as ca
import numpy as np
import pytest

from tippe_bif.numerics import StopReason, find_curve_components
from tippe_bif.numerics.curves import _distance_to_polyline, sample_grid

Z = ca.SX.sym("z", 2)
X, Y = Z[0], Z[1]
WINDOW = (-1.0, 3.0, -1.0, 2.0)
THREE = ca.Function("f", [Z], [(X**2 + Y**2 - 0.25) * ((X - 2) ** 2 + Y**2 - 0.04) * (Y - 1.5)])


def residual(f, br):
    return max(abs(float(f(p))) for p in br.x)


def fine_grid_crossings(f, window, n=(201, 151)):
    """Sign changes of f on a fine grid, as linearly interpolated edge points."""
    xs, ys, V = sample_grid(f, window, n)
    pts = []
    for axis in (0, 1):
        A = V[:, :-1] if axis == 0 else V[:-1, :]
        B = V[:, 1:] if axis == 0 else V[1:, :]
        jj, ii = np.nonzero(np.isfinite(A) & np.isfinite(B) & (A * B < 0))
        for j, i in zip(jj, ii):
            a, b = A[j, i], B[j, i]
            s = a / (a - b)
            if axis == 0:
                pts.append([xs[i] + s * (xs[i + 1] - xs[i]), ys[j]])
            else:
                pts.append([xs[i], ys[j] + s * (ys[j + 1] - ys[j])])
    return np.array(pts), (xs[1] - xs[0], ys[1] - ys[0])


def test_three_components():
    brs = find_curve_components(THREE, WINDOW, grid=(41, 31))
    assert len(brs) == 3
    closed = [b for b in brs if b.closed]
    open_ = [b for b in brs if not b.closed]
    assert len(closed) == 2 and len(open_) == 1
    for b in brs:
        assert np.all(np.isfinite(b.x))
        assert residual(THREE, b) < 1e-10
    # the ovals are the two circles, each once round
    radii = sorted(np.ptp(b.x[:, 0]) / 2 for b in closed)
    np.testing.assert_allclose(radii, [0.2, 0.5], atol=1e-3)
    for b in closed:
        assert b.stop_reasons == [StopReason.CLOSED_LOOP] and b.special_points == []
        np.testing.assert_array_equal(b.x[0], b.x[-1])
        c = np.array([2.0, 0.0]) if b.x[:, 0].mean() > 1 else np.zeros(2)
        r = 0.2 if b.x[:, 0].mean() > 1 else 0.5
        np.testing.assert_allclose(np.linalg.norm(b.x - c, axis=1), r, atol=1e-12)
    (line,) = open_
    assert line.stop_reasons == [StopReason.LEFT_WINDOW, StopReason.LEFT_WINDOW]
    eps = line.special("EP")
    assert len(eps) == 2 and line.labels == ["EP", "EP"]
    assert sorted(sp.x[0] for sp in eps) == [-1.0, 3.0]  # exactly on the boundary
    np.testing.assert_allclose(line.x[:, 1], 1.5, atol=1e-14)
    # every sign change on a much finer grid lies within one fine cell of a branch
    pts, cell = fine_grid_crossings(THREE, WINDOW)
    assert len(pts) > 100
    d = np.min([_distance_to_polyline(pts, b.x) for b in brs], axis=0)
    assert np.max(d) <= min(cell)


def test_deterministic():
    a = find_curve_components(THREE, WINDOW, grid=(41, 31))
    b = find_curve_components(THREE, WINDOW, grid=(41, 31))
    assert len(a) == len(b)
    for p, q in zip(a, b):
        np.testing.assert_array_equal(p.x, q.x)
        np.testing.assert_array_equal(p.tangent, q.tangent)
        assert p.stop_reasons == q.stop_reasons and p.labels == q.labels


@pytest.mark.parametrize("expr", [1 / (X - 0.5), ca.sign(X - 0.5), 1 / ca.sin(3 * X)])
def test_poles_and_jumps_are_not_curves(expr):
    f = ca.Function("f", [Z], [expr])
    assert find_curve_components(f, WINDOW, grid=(41, 31)) == []


def test_pole_next_to_a_real_curve():
    f = ca.Function("f", [Z], [(X**2 + Y**2 - 0.25) / (X - 1.5)])
    brs = find_curve_components(f, WINDOW, grid=(41, 31))
    assert len(brs) == 1 and brs[0].closed
    np.testing.assert_allclose(np.hypot(brs[0].x[:, 0], brs[0].x[:, 1]), 0.5, atol=1e-12)


def test_nan_region_and_parameters():
    # f(x, y; r) = sqrt(r^2 - x^2 - y^2) - 0.3: NaN outside the disc of radius r,
    # zero set is the circle of radius sqrt(r^2 - 0.09).
    z3 = ca.SX.sym("z", 3)
    f = ca.Function("f", [z3], [ca.sqrt(z3[2] ** 2 - z3[0] ** 2 - z3[1] ** 2) - 0.3])
    brs = find_curve_components(f, WINDOW, grid=(41, 31), params=[0.8])
    assert len(brs) == 1 and brs[0].closed
    np.testing.assert_allclose(np.hypot(brs[0].x[:, 0], brs[0].x[:, 1]), np.sqrt(0.64 - 0.09), atol=1e-12)


def test_crossing_lines_give_two_branches_with_branch_point():
    f = ca.Function("f", [Z], [(Y - X) * (Y + X - 0.3)])
    brs = find_curve_components(f, (-1, 1, -1, 1), grid=(30, 30))
    assert len(brs) == 2
    for b in brs:
        assert residual(f, b) < 1e-10
        (bp,) = b.special("BP")
        assert np.linalg.norm(bp.x - [0.15, 0.15]) <= 1e-9
        assert b.stop_reasons == [StopReason.LEFT_WINDOW, StopReason.LEFT_WINDOW]


def test_anisotropic_window():
    # an ellipse 600 wide and 0.0006 tall: tracing in cell units handles the scales
    f = ca.Function("f", [Z], [((X - 500) / 300) ** 2 + ((Y - 5e-4) / 3e-4) ** 2 - 1])
    brs = find_curve_components(f, (0, 1000, 0, 1e-3), grid=(25, 25))
    assert len(brs) == 1 and brs[0].closed
    assert residual(f, brs[0]) < 1e-10
