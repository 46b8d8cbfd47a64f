"""The exact Coulomb-Contensou law of a Hertz disc against the disc integral itself, and its limits and smoothness.

Nothing here uses the closed forms to check themselves: f and m are computed by two independent quadratures of
the Coulomb traction over the disc (an adaptive scipy rule in polar coordinates about the disc's centre, and a
tensor rule along the lines through the instantaneous centre of rotation), the limits are derived by hand
(docs/theory.md), and the derivatives CasADi takes are compared with finite differences of the values.
"""

import casadi as ca
import numpy as np
import pytest
from scipy import integrate

import tippe_bif as tb
from tippe_bif.model.contact_disc import FAR_SERIES_X, RIM_SERIES_Q2, disc_function, disc_resultants
from tippe_bif.model.friction import get_friction_law

HERTZ = 3 / (2 * np.pi)  # p(r) = HERTZ sqrt(1 - r^2): unit normal force on the unit disc


def quadrature_about_the_centre(s):
    """(f, m) by scipy's nested adaptive quadrature in polar coordinates (r = sin a) about the disc's centre.

    Slip v = s e_x, spin +1: the local slip is v + e_z x r, zero at the instantaneous centre r0 = (0, s), which is
    a breakpoint of both integrals.  f = int p (s - y)/|r - r0|, m = int p r.(r - r0)/|r - r0|.
    """

    def integrand(theta, a, which):
        r = np.sin(a)
        x, y = r * np.cos(theta), r * np.sin(theta)
        d = np.hypot(x, y - s)
        weight = HERTZ * np.cos(a) ** 2 * r  # p(r) r dr, dr = cos a da
        return weight * ((s - y) if which == 0 else (x * x + y * (y - s))) / d

    opts = {"epsabs": 1e-14, "epsrel": 1e-13, "limit": 400}
    ranges = [[0, 2 * np.pi], [0, np.pi / 2]]
    radial_points = [np.arcsin(s)] if s < 1 else []
    return tuple(
        integrate.nquad(
            integrand, ranges, args=(k,), opts=[{**opts, "points": [np.pi / 2]}, {**opts, "points": radial_points}]
        )[0]
        for k in (0, 1)
    )


def quadrature_along_lines(s, n_directions=4000):
    """(f, m) by a tensor rule on the lines through the instantaneous centre r0 = (0, s).

    On a line r = r0 + rho e(phi) the slip direction is e_z x e(phi) sign(rho) and the area element |rho| d rho, so
    the traction integrand is polynomial in rho times sqrt(1 - |r|^2) = sqrt((b - rho)(rho - a)): Chebyshev-U
    nodes integrate it exactly.  In phi: the trapezoid rule on [0, pi) (periodic, s < 1) or Gauss-Legendre on the
    directions that meet the disc (s > 1).
    """
    k = np.arange(1, 6)
    xi, w_xi = np.cos(k * np.pi / 6), np.pi / 6 * np.sin(k * np.pi / 6) ** 2
    if s < 1:
        phi = np.arange(n_directions) * np.pi / n_directions
        w_phi = np.full(n_directions, np.pi / n_directions)
    else:
        edge = np.arccos(1 / s)
        nodes, weights = np.polynomial.legendre.leggauss(200)
        phi, w_phi = np.pi / 2 + (np.pi / 2 - edge) * nodes, (np.pi / 2 - edge) * weights
    mid, half = -s * np.sin(phi), np.sqrt(np.maximum(1 - (s * np.cos(phi)) ** 2, 0))
    rho = mid[:, None] + half[:, None] * xi
    w = w_phi[:, None] * half[:, None] ** 2 * w_xi * HERTZ
    f = np.sum(w * (-np.sin(phi))[:, None] * rho)
    m = np.sum(w * (s * np.sin(phi)[:, None] + rho) * rho)
    return f, m


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # at s = 1: met to 1e-15 nonetheless
@pytest.mark.parametrize("s", [0.3, 0.9, 1.0, 1.05, 1.5, 3.0, 10.0])
@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_closed_form_matches_adaptive_quadrature(s):
    f, m = disc_resultants(s)
    qf, qm = quadrature_about_the_centre(s)
    assert abs(f - qf) <= 1e-12 * abs(qf) and abs(m - qm) <= 1e-12 * abs(qm)


def test_closed_form_matches_line_quadrature_everywhere():
    s = np.concatenate([np.linspace(0.02, 0.98, 25), [0.999, 1.0, 1.001, 1.02], np.geomspace(1.05, 50, 30)])
    f, m = disc_resultants(s)
    q = np.array([quadrature_along_lines(x) for x in s])
    np.testing.assert_allclose(f, q[:, 0], rtol=1e-12, atol=0)
    np.testing.assert_allclose(m, q[:, 1], rtol=1e-12, atol=0)


def test_limits_at_zero_and_infinite_slip_ratio():
    # s = 0: no net force; the torque is int p r dA = 3 int r^2 sqrt(1 - r^2) dr = 3 pi/16; f'(0) = int p x^2/r^3 = 3pi/8
    f0, m0 = disc_resultants(0.0)
    assert f0 == 0 and abs(m0 - 3 * np.pi / 16) <= 1e-15
    small = 1e-6
    assert abs(disc_resultants(small)[0] / small - 3 * np.pi / 8) <= 1e-9
    # s -> inf: the whole disc slips with v, f -> 1; the torque is the first moment of the spin's slip, m ~ 1/(5 s)
    s = np.array([1e3, 1e5, 1e8])
    f, m = disc_resultants(s)
    np.testing.assert_allclose(f, 1 - 1 / (10 * s**2), rtol=1e-13)
    np.testing.assert_allclose(5 * s * m, 1 + 5 / (70 * s**2), rtol=1e-13)
    assert disc_resultants(np.inf) == (1.0, 0.0)


def _derivatives(s):
    """CasADi's first three derivatives of (f, m) at s."""
    x = ca.SX.sym("x")
    f, m = disc_function()(x)
    outs = []
    for g in (f, m):
        d1 = ca.jacobian(g, x)
        d2 = ca.jacobian(d1, x)
        outs.append([d1, d2, ca.jacobian(d2, x)])
    fn = ca.Function("d", [x], [e for o in outs for e in o])
    return np.array([float(v) for v in fn(s)]).reshape(2, 3)


@pytest.mark.parametrize("s", [0.5, 1 - 1e-3, 1 + 1e-3, np.sqrt(1 + RIM_SERIES_Q2), 1.7, np.sqrt(FAR_SERIES_X), 5.0])
def test_derivatives_match_finite_differences(s):
    h = min(1e-4, abs(s - 1) / 20)  # the stencil stays on one side of the rim
    d = _derivatives(s)
    vals = np.array([disc_resultants(s + k * h) for k in (-2, -1, 0, 1, 2)])  # rows: offsets; cols: f, m
    first = (vals[0] - 8 * vals[1] + 8 * vals[3] - vals[4]) / (12 * h)  # fourth-order central differences
    second = (-vals[0] + 16 * vals[1] - 30 * vals[2] + 16 * vals[3] - vals[4]) / (12 * h**2)
    np.testing.assert_allclose(d[:, 0], first, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(d[:, 1], second, rtol=1e-6, atol=1e-6)


def test_smooth_across_the_numerical_switches_and_C2_but_not_C3_at_the_rim():
    # the switches between representations of one analytic function: value and three derivatives continuous
    for s in (np.sqrt(1 + RIM_SERIES_Q2), np.sqrt(FAR_SERIES_X)):
        below, above = _derivatives(s * (1 - 1e-12)), _derivatives(s * (1 + 1e-12))
        np.testing.assert_allclose(below, above, rtol=1e-9, atol=1e-9)
    # the rim s = 1: the instantaneous centre leaves the disc and f, m gain -/+ (1/5) q^5 / s, q^2 = s^2 - 1, i.e.
    # +-(1/5)(2e)^(5/2) at s = 1 + e: value and slope continuous, the second derivatives jump by +-3 sqrt(2 e) ...
    for e in (1e-6, 1e-8, 1e-10):
        below, above = _derivatives(1 - e), _derivatives(1 + e)
        second = np.array([-9 * np.pi / 16, 15 * np.pi / 32])  # second derivatives of the polynomials at s = 1
        third = np.array([-9 * np.pi / 16, 27 * np.pi / 16])  # and their third derivatives
        np.testing.assert_allclose(above[:, 0] - below[:, 0], second * 2 * e, rtol=1e-3, atol=1e-12)
        gap = (above[:, 1] - below[:, 1] - third * 2 * e) / (3 * np.sqrt(2 * e))
        np.testing.assert_allclose(gap, [1.0, -1.0], rtol=1e-2)
    # ... so the third derivatives diverge like (s - 1)^(-1/2) from above: the law is C^2 and not C^3 at the rim
    jump = [_derivatives(1 + e)[:, 2] - _derivatives(1 - e)[:, 2] for e in (1e-4, 1e-6)]
    np.testing.assert_allclose(jump[1] / jump[0], 10.0, rtol=1e-2)


def _law_function(model):
    law = get_friction_law(model)
    z, rho = ca.SX.sym("z", 3), ca.SX.sym("rho")
    out = ca.vertcat(*law(z[0], z[1], z[2], rho, 0.0))
    hess = [ca.hessian(out[i], z)[0] for i in range(3)]
    return ca.Function("law", [z, rho], [out, ca.jacobian(out, z), *hess])


@pytest.mark.parametrize(
    "z",
    [
        (0.0, 0.0, 1.3),  # zero slip: the polynomial branch, analytic in v
        (0.02, -0.01, -0.9),  # instantaneous centre inside the disc
        (0.06, 0.0406, 1.0),  # near the rim, s = 1.036
        (0.7, 0.2, 0.0),  # zero spin: analytic in omega (f even, m odd in 1/s)
        (0.3, -0.4, 2e-3),
    ],
)
def test_vector_law_derivatives_are_finite_and_match_finite_differences(z):
    fn = _law_function("contensou_exact")
    z = np.array(z, dtype=float)
    rho = 0.07
    out, jac, *hess = (np.array(v) for v in fn(z, rho))
    assert np.all(np.isfinite(jac)) and all(np.all(np.isfinite(hm)) for hm in hess)
    h = 1e-5
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        plus, minus = (np.array(fn(z + sgn * e, rho)[1]) for sgn in (1, -1))
        np.testing.assert_allclose(
            np.array([hm[:, j] for hm in hess]), ((plus - minus) / (2 * h)), rtol=1e-5, atol=1e-5
        )
        fd1 = (np.array(fn(z + e, rho)[0]) - np.array(fn(z - e, rho)[0])).ravel() / (2 * h)
        np.testing.assert_allclose(jac[:, j], fd1, rtol=1e-7, atol=1e-7)
    # the force opposes the slip and the torque the spin: the contact does negative work
    assert out[0, 0] * z[0] + out[1, 0] * z[1] + out[2, 0] * z[2] <= 0


def test_contact_resultants_of_every_law():
    v, w, rho = np.array([0.0, 0.01, 0.07, 0.3, 2.0]), 1.0, 0.07
    F, M = tb.contact_resultants("viscous", v, w, rho=rho)
    np.testing.assert_allclose(F, v)
    np.testing.assert_array_equal(M, 0)
    F, M = tb.contact_resultants("dry", v[1:], -w, rho=rho)
    np.testing.assert_allclose(F, 1.0)
    np.testing.assert_array_equal(M, 0)
    F, M = tb.contact_resultants("contensou", v, -w, rho=rho)  # the Pade forms, as printed in the seed
    np.testing.assert_allclose(F, v / (v + 8 * rho * w / (3 * np.pi)), rtol=1e-14)
    np.testing.assert_allclose(M, rho**2 * w / (5 * v + 16 * rho * w / (3 * np.pi)), rtol=1e-14)
    F, M = tb.contact_resultants("contensou_exact", v, -w, rho=rho)
    f, m = disc_resultants(v / (rho * w))
    np.testing.assert_allclose(F, f, rtol=1e-14)
    np.testing.assert_allclose(M, rho * m, rtol=1e-14)
    # both Contensou forms agree at zero slip (torque 3 pi rho/16) and slope (3pi/8)/(rho w)
    for model in ("contensou", "contensou_exact"):
        F, M = tb.contact_resultants(model, [0.0, 1e-9], 2.0, rho=rho)
        assert abs(M[0] - 3 * np.pi * rho / 16) <= 1e-15 and abs(F[1] / 1e-9 - 3 * np.pi / (8 * rho * 2)) <= 1e-6
    with pytest.raises(ValueError, match="v must be"):
        tb.contact_resultants("contensou_exact", -0.1, 1.0)
    with pytest.raises(ValueError, match="rho"):
        tb.contact_resultants("contensou_exact", 0.1, 1.0, rho=1.5)


def test_vanishing_disc_is_dry_friction():
    v, w = np.array([0.05, 0.5, 3.0]), np.array([2.0, -1.0, 0.5])
    for rho in (1e-3, 1e-6):
        F, M = tb.contact_resultants("contensou_exact", v, w, rho=rho)
        t2 = (rho * w / v) ** 2
        np.testing.assert_allclose(F, 1 - t2 / 10 - 3 * t2**2 / 280, rtol=1e-10)
        np.testing.assert_allclose(M, rho * np.sqrt(t2) * (1 / 5 + t2 / 70), rtol=1e-7)
    F, M = tb.contact_resultants("contensou_exact", v, w, rho=0.0)
    np.testing.assert_array_equal(F, 1.0)
    np.testing.assert_array_equal(M, 0.0)
    # and the averaged rates tend to those of dry friction (away from U = 0, where dry friction jumps)
    W, theta = np.array([1.5, -1.5, -1.0, 0.8]), np.array([1.0, 1.2, 2.4, 0.6])
    dry = tb.averaged_rates("dry", W, theta, lam=1.1, rho=0.07)
    exact = tb.averaged_rates("contensou_exact", W, theta, lam=1.1, rho=1e-5)
    assert np.all(np.abs(dry["U"]) > 0.2)
    for key in ("W", "theta", "c", "L_rate"):
        np.testing.assert_allclose(exact[key], dry[key], rtol=1e-6, atol=1e-8)
