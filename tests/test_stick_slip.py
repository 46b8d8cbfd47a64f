"""Exact Coulomb stick-slip (analysis/stick_slip.py) checked from outside.

Conservation on the rolling phase, a rolling precession that stays stuck, switching times against independent
computations (a numpy rigid-body solver with the rolling constraint solved from scratch; the closed-form slide of a
non-spinning top; the regularised law as delta -> 0), the atlas cell of issue 18, and Contensou friction at zero slip.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from tippe_bif.analysis.inversion import contact_slip, initial_state
from tippe_bif.analysis.outcome import outcome, rolling_family
from tippe_bif.analysis.simulation import simulate_newton_euler
from tippe_bif.analysis.sticking import rolling_launch
from tippe_bif.model.equations import regular_precession_state
from tippe_bif.model.newton_euler import from_euler_state, rotation_matrices
from tippe_bif.model.parameters import TopParameters

ALPHA, MU = 0.2, 2.25
E_Z = np.array([0.0, 0.0, 1.0])


def _rel_spread(values):
    return float(np.ptp(values) / abs(values[0]))


def _at_rest(x):
    """x with V_G set so that the contact point is at rest."""
    x = np.array(x, dtype=float)
    e_zeta = rotation_matrices(x[4:8])[:, 2]
    x[2:4] = -np.cross(x[8:11], ALPHA * e_zeta - E_Z)[:2]
    return x


def test_a_top_placed_in_rolling_precession_stays_stuck_without_creep_for_1e4_time_units():
    # the closed-form rolling precession W^2 = 1/((1 - lam) cos Theta + lam alpha) at Theta = 1.2, the contact at rest
    lam, theta = 0.9, 1.2
    params = TopParameters(lam=lam, alpha=ALPHA, mu=MU, eps=0.3)
    w, jellett, energy = (float(v) for v in rolling_family(theta, lam=lam, alpha=ALPHA))
    x0 = _at_rest(from_euler_state(regular_precession_state(w, theta, lam)))
    tr = simulate_newton_euler("dry", x0, params, np.linspace(0.0, 1e4, 2001), rtol=1e-13, atol=1e-14)
    assert tr.stop_reason == "reached end"
    assert [(p.kind, p.start, p.end) for p in tr.phases] == [("stick", 0.0, 1e4)]
    assert contact_slip(tr, ALPHA).max() < 1e-11  # no creep: the regularised law creeps at ~3 delta here
    assert np.ptp(tr.theta) < 1e-7  # it stays on the closed-form precession
    assert abs(tr.energy[0] - energy) < 1e-12 and abs(tr.jellett[0] - jellett) < 1e-12
    assert _rel_spread(tr.energy) < 1e-8 and _rel_spread(tr.jellett) < 1e-8
    assert tr.params["delta"] is None


def test_a_nutating_rolling_phase_conserves_energy_and_jellett_to_1e9():
    # launch spin 4 at tilt 0.5 with a transverse kick of 0.5: rolling with a nutation of 0.23 rad, chi <= 0.5
    params = TopParameters(lam=0.9, alpha=ALPHA, mu=MU, eps=0.3)
    x0 = rolling_launch(4.0, 0.5, params)
    x0[8] += 0.5
    x0 = _at_rest(x0)
    tr = simulate_newton_euler("dry", x0, params, np.linspace(0.0, 3000.0, 3001), rtol=1e-13, atol=1e-14)
    assert [p.kind for p in tr.phases] == ["stick"]
    assert np.ptp(tr.theta) > 0.05  # a real nutation, not a steady state
    assert _rel_spread(tr.energy) < 1e-9
    assert _rel_spread(tr.jellett) < 1e-9


# ------------------------------------------------------------------------------------------------------------------
# an independent rolling solver: numpy, full 3-d velocity, the 9 x 9 linear system (a_G, d omega, contact force)
# ------------------------------------------------------------------------------------------------------------------
def _quat_rot(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _skew(r):
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def _rolling_numpy(lam, alpha, mu):
    def solve(y):
        q, om = y[3:7], y[7:10]
        e = _quat_rot(q)[:, 2]
        r = alpha * e - E_Z
        inertia = np.eye(3) + (lam - 1) * np.outer(e, e)
        m = np.zeros((9, 9))
        rhs = np.zeros(9)
        m[0:3, 0:3], m[0:3, 6:9], rhs[0:3] = mu * np.eye(3), -np.eye(3) / alpha, -E_Z / alpha
        m[3:6, 3:6], m[3:6, 6:9], rhs[3:6] = inertia, -_skew(r) / alpha, -np.cross(om, inertia @ om)
        m[6:9, 0:3], m[6:9, 3:6], rhs[6:9] = np.eye(3), -_skew(r), -alpha * np.cross(om, np.cross(om, e))
        sol = np.linalg.solve(m, rhs)
        return sol[0:3], sol[3:6], sol[6:9]

    def field(_t, y):
        a, d_om, _ = solve(y)
        q, om = y[3:7], y[7:10]
        dq = 0.5 * np.concatenate([[-om @ q[1:]], q[0] * om + np.cross(om, q[1:])])
        return np.concatenate([a, dq, d_om])

    return field, solve


def test_stick_to_slip_time_agrees_with_an_independent_rolling_solver():
    lam, spin, tilt = 0.6, 8.2, 0.3
    base = TopParameters(lam=lam, alpha=ALPHA, mu=MU, eps=1.0)
    x0 = rolling_launch(spin, tilt, base)
    field, solve = _rolling_numpy(lam, ALPHA, MU)
    e0 = rotation_matrices(x0[4:8])[:, 2]
    v_gz = -ALPHA * np.cross(x0[8:11], e0)[2]
    y0 = np.concatenate([[x0[2], x0[3], v_gz], x0[4:8], x0[8:11]])
    sol = solve_ivp(field, (0.0, 10.0), y0, method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True)

    def chi_times_eps(t):  # chi scales exactly like 1/eps: the rolling motion does not depend on eps
        force = solve(sol.sol(t))[2]
        return np.hypot(force[0], force[1]) / force[2]

    ts = np.linspace(0.0, 10.0, 2001)
    chis = np.array([chi_times_eps(t) for t in ts])
    eps = chis.max() / 1.3  # the cone is left where chi_times_eps first reaches eps
    i = int(np.argmax(chis > eps))
    t_independent = brentq(lambda t: chi_times_eps(t) - eps, ts[i - 1], ts[i], xtol=1e-13)

    params = TopParameters(lam=lam, alpha=ALPHA, mu=MU, eps=eps)
    tr = simulate_newton_euler("dry", x0, params, np.linspace(0.0, 10.0, 401), rtol=1e-12, atol=1e-13)
    first = tr.phases[0]
    assert first.kind == "stick" and "friction cone" in first.reason
    assert abs(first.end - t_independent) < 1e-7
    assert tr.phases[1].kind == "slip"


@pytest.mark.parametrize("lam", [0.6, 1.2])
def test_slide_of_a_non_spinning_top_ends_at_the_closed_form_time(lam):
    # Upright, not spinning, G sliding at v0: at the instant the slip decelerates at eps N K, K = (1/mu + (1-alpha)^2)
    # /alpha (translation plus the rotation the friction's lever 1 - alpha about G produces); the attitude changes by
    # O(v0^2) during the slide, so t_stick / (v0/(eps K)) -> 1 like v0^2.
    eps = 0.3
    params = TopParameters(lam=lam, alpha=ALPHA, mu=MU, eps=eps)
    k = (1 / MU + (1 - ALPHA) ** 2) / ALPHA
    errors = []
    for v0 in (1e-2, 1e-3):
        x0 = np.array([0.0, 0.0, v0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        t_closed = v0 / (eps * k)
        tr = simulate_newton_euler("dry", x0, params, np.linspace(0.0, 3 * t_closed, 31), rtol=1e-12, atol=1e-14)
        assert [p.kind for p in tr.phases] == ["slip", "stick"]
        errors.append(abs(tr.phases[0].end / t_closed - 1))
    assert errors[1] < 1e-5
    assert errors[1] < errors[0] / 30  # the O(v0^2) convergence


def test_slip_stick_slip_sequence_matches_the_regularised_law_as_delta_goes_to_zero():
    # a rolling launch whose rolling motion leaves the cone: stick, slip, stick, slip, ...  The regularised law at
    # small delta must show the same switches (its slip crossing 100 delta), later by the time the slip needs to
    # grow to 100 delta (it restarts from 0 with zero acceleration) or sooner by 100 delta / decay rate, both -> 0.
    lam, spin, tilt = 0.6, 8.2, 0.3
    base = TopParameters(lam=lam, alpha=ALPHA, mu=MU, eps=1.0)
    x0 = rolling_launch(spin, tilt, base)
    params = TopParameters(lam=lam, alpha=ALPHA, mu=MU, eps=0.062)  # the rolling chi spans 0.70 .. 1.06
    grid = np.linspace(0.0, 2.0, 4001)
    exact = simulate_newton_euler("dry", x0, params, grid, rtol=1e-11, atol=1e-12)
    kinds = [p.kind for p in exact.phases]
    assert kinds == ["stick", "slip", "stick", "slip", "stick", "slip"], exact.phases
    switches = np.array([p.end for p in exact.phases[:5]])
    misses = []
    for delta in (1e-5, 1e-6):
        reg = simulate_newton_euler("dry", x0, params, grid, delta=delta, rtol=1e-11, atol=1e-13)
        slipping = contact_slip(reg, ALPHA) > 100 * delta
        flips = grid[1:][slipping[1:] != slipping[:-1]]
        assert len(flips) == 5, flips
        misses.append(np.abs(flips - switches).max())
    # the largest miss is a restart: the slip grows like (t - t_switch)^2, so its lag behind the exact switch
    # scales like sqrt(100 delta) -- a factor sqrt(10) per decade of delta
    assert misses[1] < 0.03, misses
    assert misses[0] / misses[1] > 2.5, misses


def test_sliding_phase_converges_to_the_regularised_law_as_delta_goes_to_zero():
    # during the launch slide (|v_P| >> delta) the regularised force is Coulomb's to a relative delta^2/(2 |v|^2)
    params = TopParameters(lam=0.9, alpha=ALPHA, mu=MU, eps=0.05)
    x0 = initial_state(8.2, 0.05)
    grid = np.linspace(0.0, 1.0, 11)  # the slide ends at t ~ 1.24
    exact = simulate_newton_euler("dry", x0, params, grid, rtol=1e-12, atol=1e-13)
    assert [p.kind for p in exact.phases] == ["slip"]
    errors = []
    for delta in (1e-1, 1e-2, 1e-3):
        reg = simulate_newton_euler("dry", x0, params, grid, delta=delta, rtol=1e-12, atol=1e-13)
        errors.append(np.abs(reg.x - exact.x).max())
    # second order in delta: each decade of delta gains about two decades
    assert errors[1] < errors[0] / 30 and errors[2] < errors[1] / 30, errors


def test_issue_18_cell_ends_upright_and_rolling_for_good():
    # lam = 0.6, spin 8.2, eps 0.05, tilt 0.05: the regularised law (delta = 1e-6) creeps, restarts slipping at
    # t ~ 80 and ends "tilted"; Coulomb's law itself keeps the top rolling upright
    o = outcome("dry", lam=0.6, spin=8.2, eps=0.05, tilt=0.05)
    assert o.contact == "stick-slip" and o.delta is None
    assert o.final == "upright" and o.settled
    assert [p.kind for p in o.phases] == ["slip", "stick"]
    assert o.slip_died and o.t_stick == o.phases[-1].start
    assert abs(o.jellett_end / o.jellett_start - 1) < 1e-6  # no pivot torque: Jellett's L survives the slide


@pytest.mark.parametrize("model", ["contensou", "contensou_exact"])
def test_contensou_force_is_smooth_at_zero_slip_while_the_top_spins(model):
    # f(v) near v = 0 at spin w != 0 is linear in v (f ~ -v/(c rho |w|)): no jump, so no stick phase is needed, and
    # the slip regularisation delta plays no part (runs at delta = 1e-6 and 1e-10 agree)
    from tippe_bif.model.friction import contact_resultants

    v = np.array([1e-9, 1e-7, 1e-5])
    force, _ = contact_resultants(model, v, 5.0 * np.ones(3), rho=0.07)
    slope = force / v
    assert np.all(np.isfinite(slope)) and np.ptp(slope) / slope[0] < 1e-3
    params = TopParameters(lam=0.9, alpha=ALPHA, mu=MU, rho=0.07, eps=0.3)
    x0 = rolling_launch(8.2, 0.05, params)  # start at zero slip
    grid = np.linspace(0.0, 5.0, 51)
    runs = [simulate_newton_euler(model, x0, params, grid, delta=d, rtol=1e-11, atol=1e-12) for d in (1e-6, 1e-10)]
    assert np.abs(runs[0].x - runs[1].x).max() < 1e-6
    slip = contact_slip(runs[1], ALPHA)
    assert slip[1:].min() > 1e-6  # it slips at once and keeps slipping: the force never holds the contact at rest


@pytest.mark.parametrize(
    ("lam", "spin", "which", "tol"),
    [
        (0.9, 8.2, "gyroscopic", 0.02),
        (1.5, 8.2, "gyroscopic", 0.02),
        (0.9, 1.0, "rigid", 0.03),
        (1.5, 1.0, "rigid", 0.05),
    ],
)
def test_launch_slide_time_against_the_two_contact_inverse_masses(lam, spin, which, tol):
    # The exact slide (first slip phase) against v0/(eps K): K of a top at rest (slow spin, the slide much shorter
    # than a nutation period) or the gyroscopic K_g (fast spin, the slide longer than a nutation period).
    from tippe_bif.analysis.sticking import contact_inverse_mass, gyroscopic_contact_inverse_mass

    eps, tilt = 0.05, 0.05
    params = TopParameters(lam=lam, alpha=ALPHA, mu=MU, eps=eps)
    v0 = spin * np.sin(tilt)
    k = gyroscopic_contact_inverse_mass(lam, ALPHA, MU) if which == "gyroscopic" else contact_inverse_mass(ALPHA, MU)
    grid = np.linspace(0.0, 3 * v0 / (eps * contact_inverse_mass(ALPHA, MU)), 61)
    tr = simulate_newton_euler("dry", initial_state(spin, tilt), params, grid, rtol=1e-10, atol=1e-11)
    assert tr.phases[0].kind == "slip" and tr.phases[1].kind == "stick"
    assert abs(tr.phases[0].end / (v0 / (eps * k)) - 1) < tol
    # v0/(eps K) bounds the fast slide from above only where lam (1 - alpha) < 1
    if which == "gyroscopic":
        assert (tr.phases[0].end < v0 / (eps * contact_inverse_mass(ALPHA, MU))) == (lam * (1 - ALPHA) < 1)
