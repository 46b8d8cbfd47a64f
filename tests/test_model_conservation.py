"""Physics checks of the full Euler-angle equations: conservation laws and balance laws.

Nothing here is compared with numbers from the code itself: energy and the momenta are conserved
without friction, Jellett's integral survives any contact force applied at P alone, and the energy
changes exactly by the power of the contact forces.
"""

import numpy as np
import pytest

from conftest import MODELS, SEED_LAMBDAS
from tippe_bif.analysis.simulation import simulate
from tippe_bif.model.equations import full_model, regular_precession_state
from tippe_bif.model.parameters import ParameterError, TopParameters


def nutating_start(lam, W=1.3, theta=1.0):
    return regular_precession_state(W, theta, lam, omega_x=0.15, v_g=(0.02, -0.01))


@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_frictionless_motion_conserves_energy_and_momenta(lam):
    params = TopParameters(lam, eps=0.0)
    traj = simulate("dry", nutating_start(lam), params, np.linspace(0, 100, 401), rtol=1e-13, atol=1e-14)
    assert traj.stop_reason == "reached end"
    for q in (traj.energy, traj.u, traj.upsilon):
        scale = max(abs(q[0]), 1.0)
        assert np.max(np.abs(q - q[0])) / scale < 1e-9
    # the nutation is real: theta moves by much more than the tolerance
    assert np.ptp(traj.column("theta")) > 0.05


@pytest.mark.parametrize("model", ["viscous", "dry"])
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_jellett_integral_survives_viscous_and_dry_friction(model, lam):
    params = TopParameters(lam, eps=0.05)
    traj = simulate(model, nutating_start(lam), params, np.linspace(0, 100, 401), rtol=1e-12, atol=1e-13)
    assert traj.stop_reason == "reached end"
    assert np.max(np.abs(traj.jellett - traj.jellett[0])) < 1e-8
    # friction is really acting: energy is dissipated and u changes
    assert traj.energy[-1] < traj.energy[0] - 1e-3
    assert np.ptp(traj.u) > 1e-3


@pytest.mark.parametrize("model", ["contensou", "contensou_exact"])
def test_contensou_breaks_jellett_by_the_pivot_torque_balance(model):
    """dL/dt = (eps/alpha) N m_r (1 - alpha cos theta): the pivot couple about e_Z projects on e_Z and e_zeta."""
    from tippe_bif.model.friction import contact_resultants

    lam = 0.9
    params = TopParameters(lam, eps=0.05)
    t = np.linspace(0, 50, 5001)
    traj = simulate(model, nutating_start(lam), params, t, rtol=1e-12, atol=1e-13)
    theta, om_y, om_z = traj.column("theta"), traj.column("Omega_y"), traj.column("Omega_z")
    spin = om_y * np.sin(theta) + om_z * np.cos(theta)
    # the pivot torque does not depend on the direction of slip, only its size; the slip is recomputed
    # from the state with the same kinematics v_P = v_G + omega x r_GP written out by hand here
    psi = traj.column("psi")
    v_gx = traj.column("V_GX") * np.cos(psi) + traj.column("V_GY") * np.sin(psi)
    v_gs = -traj.column("V_GX") * np.sin(psi) + traj.column("V_GY") * np.cos(psi)
    slip_x = v_gx - (np.cos(theta) - params.alpha) * om_y + np.sin(theta) * om_z
    slip_s = v_gs + (1 - params.alpha * np.cos(theta)) * traj.column("Omega_x")
    slip = np.hypot(slip_x, slip_s)
    if model == "contensou_exact":  # the run crosses the rim s = 1 of the disc law, where it is only C^2
        ratio = slip / (params.rho * np.abs(spin))
        assert ratio.min() < 0.5 and ratio.max() > 2
    pivot = -np.sign(spin) * contact_resultants(model, slip, spin, rho=params.rho)[1]
    rate = params.eps / params.alpha * traj.normal * pivot * (1 - params.alpha * np.cos(theta))
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
    change = traj.jellett - traj.jellett[0]
    assert np.ptp(change) > 1e-2  # Jellett really is broken
    assert np.max(np.abs(change - integral)) < 1e-6  # trapezoid error of the quadrature, h = 0.01


@pytest.mark.parametrize("model", [*MODELS, "contensou_exact"])
def test_energy_changes_by_the_power_of_the_contact_forces(model, rng):
    """dE/dt along the vector field equals the friction power (eps/alpha) N (f . v_P + m_r omega_Z)."""
    import casadi as ca

    from tippe_bif.model.equations import invariant_expressions, symbols

    fm = full_model(model)
    x, p, delta = symbols()
    energy = invariant_expressions(x, p)[0]
    dE = ca.Function("dE", [x, p, delta], [ca.jtimes(energy, x, fm.rhs(x, p, delta))])
    for _ in range(20):
        lam = rng.uniform(0.3, 1.9)
        params = TopParameters(lam, alpha=rng.uniform(0.05, 0.6), mu=rng.uniform(0.5, 4), eps=0.05)
        state = [*rng.normal(0, 0.3, 2), *rng.normal(0, 1.5, 3), rng.uniform(0.2, 2.9), rng.uniform(0, 6), 0.3]
        got = float(dE(state, params.vector(), 1e-6))
        want = float(fm.power(state, params.vector(), 1e-6))
        assert got == pytest.approx(want, rel=1e-10, abs=1e-12)
        if model == "viscous" and float(fm.normal(state, params.vector(), 1e-6)) > 0:
            assert want <= 0.0  # with contact kept, viscous friction only dissipates


@pytest.mark.parametrize("model", ["viscous", "dry"])
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_rolling_regular_precession_is_a_steady_motion(model, lam):
    """W^2 = 1/((1 - lam) cos Theta + lam alpha): no slip at P, hence no friction, hence steady."""
    params = TopParameters(lam, eps=0.05)
    thetas = [0.4, 1.2, 2.0, 2.7]
    for theta in thetas:
        denom = (1 - lam) * np.cos(theta) + lam * params.alpha
        if denom <= 0:
            continue
        W = 1 / np.sqrt(denom)
        traj = simulate(
            model, regular_precession_state(W, theta, lam), params, np.linspace(0, 100, 101), rtol=1e-12, atol=1e-13
        )
        th = traj.column("theta")
        precession_rate = traj.column("Omega_y") / np.sin(th)
        assert np.max(np.abs(th - theta)) < 1e-8
        assert np.max(np.abs(precession_rate - W)) < 1e-8


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"lam": 0.0}, "lam"),
        ({"lam": -1}, "lam"),
        ({"lam": 2.5}, "lam"),
        ({"lam": 1, "alpha": 1.0}, "alpha"),
        ({"lam": 1, "alpha": 0}, "alpha"),
        ({"lam": 1, "mu": 0}, "mu"),
        ({"lam": 1, "rho": -0.1}, "rho"),
        ({"lam": 1, "eps": -1e-3}, "eps"),
        ({"lam": "abc"}, "lam"),
        ({"lam": float("nan")}, "lam"),
    ],
)
def test_bad_parameters_are_rejected_with_name_and_range(kwargs, name):
    with pytest.raises(ParameterError) as err:
        TopParameters(**kwargs)
    msg = str(err.value)
    assert msg.startswith(name) and ("(" in msg or "[" in msg)
    assert "\n" not in msg


def test_the_triangle_inequality_bound_is_accepted():
    assert TopParameters(2.0).lam == 2.0
