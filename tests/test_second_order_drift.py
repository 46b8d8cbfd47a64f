"""The drift of (W, Theta) at finite nutation amplitude, O(c^2) (issue 13, part 1), checked from outside.

Three independent oracles:
  * full simulations at small eps: the drift measured at c = 0.05 and 0.07 is matched at least ten times
    better by the corrected drift than by the zero-amplitude one, for each law, at points away from its kinks
    (c omega0 <= 0.2 |U| for dry and Contensou friction);
  * a quadrature over the exact frictionless nutation orbit (scipy, no expansion in c) of the full model's
    eps-derivative of (du, dupsilon)/dtau: the corrected drift differs from it by O(c^4);
  * Jellett's L, conserved along every full motion with viscous or dry friction: grad(L) . (dW, dTheta) = 0.
"""

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from tippe_bif import averaged_rates
from tippe_bif.analysis.projection import measured_slow_rates
from tippe_bif.analysis.simulation import simulate
from tippe_bif.analysis.validation import integrate_averaged, validate_averaging
from tippe_bif.model.equations import full_model, regular_precession_state
from tippe_bif.model.parameters import TopParameters

ALPHA, MU, RHO = 0.2, 2.25, 0.07
# (law, W, Theta, lam): c omega0 / |U| <= 0.2 at c = 0.07 for the kinked laws, spin far from zero
POINTS = [
    ("viscous", 1.4, 1.6, 0.9),
    ("viscous", -2.2, 1.0, 1.5),
    ("dry", 1.4, 1.6, 0.6),
    ("dry", 0.5, 1.9, 1.5),
    ("contensou", 2.2, 2.2, 0.6),
    ("contensou", 1.1, 2.6, 0.6),
]


def momenta_jacobian(W, th):
    """d(u, upsilon)/d(W, Theta) from u = W cos - 1/W, upsilon = W - cos/W."""
    return np.array([[np.cos(th) + 1 / W**2, -W * np.sin(th)], [1 + np.cos(th) / W**2, np.sin(th) / W]])


def orbit_averaged_drift(model, W, th, lam, c):
    """(dW, dTheta)/dtau / eps averaged over the frictionless nutation orbit of theta-amplitude c, by quadrature.

    The orbit is integrated exactly (energy h = V''(Theta) c^2 / 2 above the precession, from the turning
    point theta_max back to it); the rates of (u, upsilon) come from the full equations' right-hand side,
    differentiated in eps by central differences.
    """
    fm = full_model(model)
    x, p = ca.SX.sym("x", 8), ca.SX.sym("p", 5)
    _E, u_x, ups_x, _L = fm.invariants(x, p)
    xdot = fm.rhs(x, p, 0.0)
    momenta_rates = ca.Function(
        "mr", [x, p], [ca.vertcat(ca.dot(ca.gradient(u_x, x), xdot), ca.dot(ca.gradient(ups_x, x), xdot))]
    )
    u0, v0 = W * np.cos(th) - 1 / W, W - np.cos(th) / W

    def rates_per_eps(angle, om_x, step=1e-5):
        state = [0, 0, om_x, (v0 - u0 * np.cos(angle)) / np.sin(angle), u0 / lam, angle, 0, 0]
        plus = np.array(momenta_rates(state, [lam, ALPHA, MU, RHO, step])).ravel()
        minus = np.array(momenta_rates(state, [lam, ALPHA, MU, RHO, -step])).ravel()
        return (plus - minus) / (2 * step)

    def V(a):
        return (v0 - u0 * np.cos(a)) ** 2 / (2 * np.sin(a) ** 2) + u0**2 / (2 * lam) - np.cos(a)

    def dV(a):
        s, co = np.sin(a), np.cos(a)
        q = v0 - u0 * co
        return q * u0 / s - q**2 * co / s**3 + s

    def mass(a):
        return 1 + MU * ALPHA**2 * np.sin(a) ** 2

    def rhs(_t, y):
        a, om = y[0], y[1]
        dm = 2 * MU * ALPHA**2 * np.sin(a) * np.cos(a)
        return [om, -(0.5 * dm * om**2 + dV(a)) / mass(a), *rates_per_eps(a, om)]

    V2 = (dV(th + 1e-5) - dV(th - 1e-5)) / 2e-5
    top = brentq(lambda a: V(a) - V(th) - 0.5 * V2 * c**2, th + 1e-12, th + 3 * c)
    period = 2 * np.pi / np.sqrt(V2 / mass(th))

    def back_at_top(_t, y):
        return y[1]

    back_at_top.direction = -1  # Omega_x turns from + to -: theta at its maximum again
    sol = solve_ivp(rhs, [0, 1.5 * period], [top, 0, 0, 0], method="DOP853", rtol=1e-12, atol=1e-14, events=back_at_top)
    k = np.nonzero(sol.t_events[0] > 0.5 * period)[0][0]
    t_end, y_end = sol.t_events[0][k], sol.y_events[0][k]
    return np.linalg.solve(momenta_jacobian(W, th), y_end[2:] / t_end)


def drift(model, W, th, lam, c, amplitude="theta"):
    r = averaged_rates(model, W, th, lam=lam, amplitude=amplitude, c=c)
    return np.array([float(r["W"]), float(r["theta"])]), np.array([float(r["W0"]), float(r["theta0"])])


@pytest.mark.parametrize("model, W, th, lam", POINTS)
def test_corrected_drift_matches_the_exact_orbit_average_to_fourth_order(model, W, th, lam):
    errors = []
    for c in (0.02, 0.04):
        second, zero = drift(model, W, th, lam, c)
        exact = orbit_averaged_drift(model, W, th, lam, c)
        errors.append((np.linalg.norm(exact - second), np.linalg.norm(exact - zero)))
    (e2_small, e0_small), (e2_large, e0_large) = errors
    assert 3.0 < e0_large / e0_small < 5.0  # the zero-amplitude drift is off by O(c^2) ...
    assert e2_large < 0.02 * e0_large  # ... the corrected one by far less,
    assert e2_large / e2_small > 10.0  # and its error shrinks like c^4 (16 for a factor 2 in c)


EPS = 2e-6
PERIODS = 40


@pytest.mark.parametrize("model, W, th, lam", POINTS)
def test_corrected_drift_matches_full_simulation_ten_times_better(model, W, th, lam):
    for c in (0.05, 0.07):
        second, zero = drift(model, W, th, lam, c)
        omega0 = float(averaged_rates(model, W, th, lam=lam)["omega0"])
        period = 2 * np.pi / omega0
        x0 = regular_precession_state(W, th, lam, omega_x=c * omega0)  # theta-amplitude c: h = m omega0^2 c^2/2
        traj = simulate(
            model,
            x0,
            TopParameters(lam, eps=EPS),
            np.arange(0.0, PERIODS * period, period / 40),
            rtol=1e-12,
            atol=1e-14,
        )
        assert traj.stop_reason == "reached end"
        got = measured_slow_rates(traj, W, EPS)
        measured = np.array([got["W"], got["theta"]])
        err2, err0 = np.linalg.norm(measured - second), np.linalg.norm(measured - zero)
        assert err2 * 10 <= err0, (model, W, th, lam, c, err2, err0)


@pytest.mark.parametrize("model, W, th, lam", POINTS)
def test_c2_term_is_even_and_vanishes_with_c(model, W, th, lam):
    zero = drift(model, W, th, lam, 0.0)[0]
    assert np.array_equal(zero, drift(model, W, th, lam, 0.0)[1])  # c = 0 is the zero-amplitude drift
    coefficients = []
    for c in (1e-3, 1e-2, 0.1):
        plus, minus = drift(model, W, th, lam, c)[0], drift(model, W, th, lam, -c)[0]
        assert np.array_equal(plus, minus)
        coefficients.append((plus - zero) / c**2)
    assert np.allclose(coefficients[0], coefficients[1], rtol=1e-6) and np.allclose(coefficients[1], coefficients[2])
    assert np.linalg.norm(drift(model, W, th, lam, 1e-8)[0] - zero) <= 1e-14 * (1 + np.linalg.norm(zero))


@pytest.mark.parametrize("model, W, th, lam", POINTS)
def test_every_amplitude_measure_gives_the_same_drift_for_the_same_orbit(model, W, th, lam):
    """One orbit, four names for its size: h = V'' c^2/2 fixes c~ = sqrt(2h)/omega0, h and h/omega0."""
    c = 0.06
    r = averaged_rates(model, W, th, lam=lam)
    omega0 = float(r["omega0"])
    mass = 1 + MU * ALPHA**2 * np.sin(th) ** 2
    h = 0.5 * mass * omega0**2 * c**2
    want = drift(model, W, th, lam, c, "theta")[0]
    for measure, value in (("paper", np.sqrt(2 * h) / omega0), ("energy", h), ("action", h / omega0)):
        np.testing.assert_allclose(drift(model, W, th, lam, value, measure)[0], want, rtol=1e-12)


@pytest.mark.parametrize("model", ["viscous", "dry"])
def test_corrected_drift_keeps_jellett_L(model):
    W, th = np.meshgrid(np.linspace(-3, 3, 12), np.linspace(0.1, np.pi - 0.1, 11))
    grad_L = np.stack(
        [1 + np.cos(th) / W**2 - ALPHA * (np.cos(th) + 1 / W**2), np.sin(th) / W + ALPHA * W * np.sin(th)]
    )
    for lam in (0.6, 1.1):
        for c in (0.0, 0.05, 0.1, 0.3):
            r = averaged_rates(model, W, th, lam=lam, amplitude="theta", c=c)
            rate = np.stack([r["W"], r["theta"]])
            ok = np.isfinite(rate[0])
            assert ok.sum() > 100
            along = np.abs(np.sum(grad_L * rate, axis=0))[ok]
            scale = 1 + (np.linalg.norm(grad_L, axis=0) * np.linalg.norm(rate, axis=0))[ok]
            assert np.max(along / scale) <= 1e-12


def test_bad_amplitude_values_are_refused():
    with pytest.raises(ValueError, match="c must be"):
        averaged_rates("viscous", 1.0, 1.0, lam=0.9, amplitude="energy", c=-1.0)
    with pytest.raises(ValueError, match="c must be"):
        averaged_rates("viscous", 1.0, 1.0, lam=0.9, c=np.nan)


@pytest.mark.parametrize("model, W, th, lam", [POINTS[0], POINTS[2], POINTS[4]])
def test_second_order_slow_system_tracks_the_full_motion_better(model, W, th, lam):
    """eps = 1e-3, c0 = 0.1: the O(c^2) drift dominates the error of the first-order run; the order-2 run removes it."""
    row = validate_averaging(model, lam=lam, eps=1e-3, starts=[(W, th, 0.1)], t_max=150.0).rows[0]
    assert row["stop_avg"] == row["stop_avg_o2"] == "reached end" and row["t_end"] == row["t_end_o2"]
    assert row["W_excursion"] > 0.05
    assert row["max_dW_o2"] * 3 <= row["max_dW"] and row["max_dTheta_o2"] * 3 <= row["max_dTheta"], row


@pytest.mark.parametrize("model", ["viscous", "dry"])
def test_second_order_slow_system_keeps_jellett_L(model):
    sol = integrate_averaged(model, 1.4, 1.6, 0.1, lam=0.6, eps=1e-3, t_grid=np.linspace(0, 300, 101), order=2)
    ok = np.isfinite(sol.jellett)
    assert ok.sum() > 50
    assert np.max(np.abs(sol.jellett[ok] - sol.jellett[0])) <= 1e-9
