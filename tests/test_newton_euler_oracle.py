"""The space-frame Newton-Euler model as an independent oracle for the Euler-angle equations.

The two formulations share only the friction laws and the parameter conventions; the equations of motion,
the normal force and the invariants are derived and coded independently (see the docstring of
tippe_bif.model.newton_euler).  Checks:
  * pointwise: the Euler-angle vector field, pushed through the Euler -> quaternion map, equals the
    Newton-Euler vector field (and N, the power and the invariants agree) at random states and tops;
  * pointwise balance laws of the Newton-Euler field itself, including at theta = 0 and theta = pi:
    dE/dt = friction power, dL/dt = 0 without pivot torque, d|q|^2/dt = 0 on |q| = 1;
  * trajectories of both models agree to 1e-8 over 50 time units for every law and every seed lambda;
  * frictionless conservation and passage through the upright attitude in the Newton-Euler model.
"""

import casadi as ca
import numpy as np
import pytest

from conftest import MODELS, SEED_LAMBDAS
from tippe_bif.analysis.simulation import simulate, simulate_newton_euler
from tippe_bif.model.equations import full_model, regular_precession_state
from tippe_bif.model.newton_euler import (
    N_STATE,
    attitude_matrix,
    from_euler_state,
    newton_euler_model,
    rotation_matrices,
    to_euler_angles,
)
from tippe_bif.model.parameters import TopParameters

DELTA = 1e-6


def nutating_start(lam, W=1.3, theta=1.0):
    return regular_precession_state(W, theta, lam, omega_x=0.15, v_g=(0.02, -0.01))


def _euler_to_ne_jacobian():
    """d(NE state)/d(Euler state) of the map of from_euler_state, built symbolically (independent of numpy code)."""
    xe = ca.SX.sym("xe", 8)
    vx, vy, ox, oy, oz, th, ps, ph = ca.vertsplit(xe)
    st, ct, sp, cp = ca.sin(th), ca.cos(th), ca.sin(ps), ca.cos(ps)
    om = ox * ca.vertcat(cp, sp, 0) + oy * ca.vertcat(-sp * ct, cp * ct, st) + oz * ca.vertcat(sp * st, -cp * st, ct)

    def qmul(a, b):
        return ca.vertcat(a[0] * b[0] - ca.dot(a[1:], b[1:]), a[0] * b[1:] + b[0] * a[1:] + ca.cross(a[1:], b[1:]))

    q = qmul(
        qmul(ca.vertcat(ca.cos(ps / 2), 0, 0, ca.sin(ps / 2)), ca.vertcat(ca.cos(th / 2), ca.sin(th / 2), 0, 0)),
        ca.vertcat(ca.cos(ph / 2), 0, 0, ca.sin(ph / 2)),
    )
    ne = ca.vertcat(0, 0, vx, vy, q, om)
    return ca.Function("map", [xe], [ne]), ca.Function("J", [xe], [ca.jacobian(ne, xe)])


def _euler_rotation(theta, psi, phi):
    def rz(a):
        return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])

    rx = np.array([[1, 0, 0], [0, np.cos(theta), -np.sin(theta)], [0, np.sin(theta), np.cos(theta)]])
    return rz(psi) @ rx @ rz(phi)


def _random_top_and_state(rng, theta=None):
    lam = rng.uniform(0.4, 2.0)
    params = TopParameters(
        lam, alpha=rng.uniform(0.05, 0.6), mu=rng.uniform(0.5, 4.0), rho=rng.uniform(0, 0.2), eps=rng.uniform(0.0, 0.3)
    )
    th = rng.uniform(0.1, np.pi - 0.1) if theta is None else theta
    xe = np.r_[rng.normal(size=5) * [0.3, 0.3, 1.0, 1.0, 2.0], th, rng.uniform(-3, 3, 2)]
    return params, xe


# ---------------------------------------------------------------------------------------------------------
# conversions
# ---------------------------------------------------------------------------------------------------------
def test_conversions_round_trip_and_match_the_euler_convention(rng):
    fmap, _ = _euler_to_ne_jacobian()
    for _ in range(50):
        _, xe = _random_top_and_state(rng)
        xe[6:] = rng.uniform(-np.pi + 0.01, np.pi - 0.01, 2)
        xn = from_euler_state(xe, lam=1.0, position=(0.3, -0.2))
        assert xn.shape == (N_STATE,)
        assert abs(np.linalg.norm(xn[4:8]) - 1) < 1e-15
        np.testing.assert_allclose(xn[2:], np.array(fmap(xe)).ravel()[2:], atol=1e-14)
        np.testing.assert_allclose(to_euler_angles(xn), xe, atol=1e-12)
        # the quaternion's rotation is Rz(psi) Rx(theta) Rz(phi), and its third column is e_zeta of equations.py
        rot = np.array(ca.DM(attitude_matrix(ca.DM(xn[4:8]))))
        np.testing.assert_allclose(rotation_matrices(2.0 * xn[4:8]), rot, atol=1e-15)  # only q/|q| matters
        np.testing.assert_allclose(rot, _euler_rotation(xe[5], xe[6], xe[7]), atol=1e-14)
        th, ps = xe[5], xe[6]
        np.testing.assert_allclose(
            rot[:, 2], [np.sin(ps) * np.sin(th), -np.cos(ps) * np.sin(th), np.cos(th)], atol=1e-14
        )


# ---------------------------------------------------------------------------------------------------------
# pointwise comparison of the two vector fields
# ---------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", [*MODELS, "contensou_exact"])
def test_vector_fields_normal_force_power_and_invariants_agree_pointwise(model, rng):
    _, jac = _euler_to_ne_jacobian()
    fm, ne = full_model(model), newton_euler_model(model)
    for _ in range(100):
        params, xe = _random_top_and_state(rng)
        p = params.vector()
        xn = from_euler_state(xe, params.lam)
        f_euler = np.array(jac(xe) @ fm.rhs(xe, p, DELTA)).ravel()
        f_ne = np.array(ne.rhs(xn, p, DELTA)).ravel()
        scale = max(1.0, np.abs(f_ne).max())
        assert np.abs(f_ne[2:] - f_euler[2:]).max() / scale < 1e-12  # position rows have no Euler analogue
        assert abs(float(fm.normal(xe, p, DELTA)) - float(ne.normal(xn, p, DELTA))) < 1e-12
        assert abs(float(fm.power(xe, p, DELTA)) - float(ne.power(xn, p, DELTA))) < 1e-12
        for a, b in zip(fm.invariants(xe, p), ne.invariants(xn, p)):
            assert abs(float(a) - float(b)) < 1e-12


@pytest.mark.parametrize("model", [*MODELS, "contensou_exact"])
def test_newton_euler_balance_laws_hold_pointwise_including_upright_and_inverted(model, rng):
    ne = newton_euler_model(model)
    x, p, d = ca.SX.sym("x", N_STATE), ca.SX.sym("p", 5), ca.SX.sym("d")
    f = ne.rhs(x, p, d)
    energy, u, upsilon, jel = ne.invariants(x, p)
    rates = ca.Function(
        "rates", [x, p, d], [ca.jtimes(energy, x, f), ca.jtimes(jel, x, f), ca.jtimes(ca.dot(x[4:8], x[4:8]), x, f)]
    )
    for theta in (None, None, None, 0.0, np.pi, 1e-3):
        params, xe = _random_top_and_state(rng, theta)
        xn = from_euler_state(xe, params.lam)
        if theta is not None:  # set the attitude directly, bypassing Euler angles: axis at angle theta from e_Z
            xn[4:8] = [np.cos(theta / 2), np.sin(theta / 2), 0.0, 0.0]
        p_ = params.vector()
        dE, dL, dq2 = (float(v) for v in rates(xn, p_, DELTA))
        assert np.isfinite(np.array(ne.rhs(xn, p_, DELTA))).all()
        assert abs(dE - float(ne.power(xn, p_, DELTA))) < 1e-12
        assert abs(dq2) < 1e-13
        if not ne.law.has_pivot_torque:
            assert abs(dL) < 1e-12


# ---------------------------------------------------------------------------------------------------------
# trajectories
# ---------------------------------------------------------------------------------------------------------
# rtol 1e-14: with dry friction the slip of this start passes within ~6e-7 of zero (t ~ 39 for lam = 0.6),
# comparable to the regularisation delta = 1e-6, where the force turns round abruptly.  There the integration
# error of EACH model (not a model difference: the vector fields agree to 1e-15) reaches, in the attitude,
# ~1e-7 at rtol 1e-12, ~1e-8 at rtol 1e-13 and ~1e-9 at rtol 1e-14; viscous/Contensou need only rtol 1e-12.
RTOL, ATOL = 1e-14, 1e-15


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_newton_euler_and_euler_angle_trajectories_agree(model, lam):
    params = TopParameters(lam, alpha=0.2, mu=2.25, rho=0.07, eps=0.05)
    t = np.linspace(0.0, 50.0, 401)
    xe0 = nutating_start(lam)
    te = simulate(model, xe0, params, t, delta=DELTA, rtol=RTOL, atol=ATOL)
    tn = simulate_newton_euler(model, from_euler_state(xe0, lam), params, t, delta=DELTA, rtol=RTOL, atol=ATOL)
    assert te.stop_reason == "reached end" and tn.stop_reason == "reached end"
    eu = tn.euler()
    # V_G, Omega_x, Omega_y, Omega_z, theta
    assert np.abs(eu[:, :6] - te.x[:, :6]).max() < 1e-8
    # the whole attitude, compared as rotation matrices (well conditioned even where psi, phi are not)
    rot_ne = rotation_matrices(tn.x[:, 4:8])
    rot_e = np.array([_euler_rotation(*row[5:8]) for row in te.x])
    assert np.abs(rot_ne - rot_e).max() < 1e-8
    for a, b in (
        (te.energy, tn.energy),
        (te.u, tn.u),
        (te.upsilon, tn.upsilon),
        (te.jellett, tn.jellett),
        (te.normal, tn.normal),
    ):
        assert np.abs(a - b).max() < 1e-8
    # the comparison is not vacuous: friction acts and the top nutates
    assert te.energy[0] - te.energy[-1] > 0.1
    assert np.ptp(te.x[:, 5]) > 0.2
    if model in ("viscous", "dry"):
        assert np.ptp(tn.jellett) < 1e-8


@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_frictionless_newton_euler_conserves_energy_and_momenta(lam):
    params = TopParameters(lam, eps=0.0)
    t = np.linspace(0.0, 100.0, 401)
    tn = simulate_newton_euler("dry", from_euler_state(nutating_start(lam), lam), params, t, rtol=1e-13, atol=1e-14)
    assert tn.stop_reason == "reached end"
    for q in (tn.energy, tn.u, tn.upsilon):
        assert np.max(np.abs(q - q[0])) / max(abs(q[0]), 1.0) < 1e-9
    assert np.ptp(tn.theta) > 0.05
    # no friction: the horizontal velocity of G is constant and G moves uniformly
    assert np.abs(tn.x[:, 2:4] - tn.x[0, 2:4]).max() < 1e-12
    np.testing.assert_allclose(tn.x[:, 0], tn.x[0, 2] * t, atol=1e-9)


def _through_upright_start(lam, theta0=1e-3, omega_x=0.5, om_z=3.0):
    """Upsilon = u exactly, so the frictionless axis swings through the vertical (theta = 0) every nutation."""
    om_y = lam * om_z * (1 - np.cos(theta0)) / np.sin(theta0)
    return [0.0, 0.0, omega_x, om_y, om_z, theta0, 0.0, 0.0]


@pytest.mark.parametrize("lam", (0.6, 1.5))
def test_newton_euler_integrates_through_the_upright_attitude(lam):
    params = TopParameters(lam, eps=0.0)
    t = np.linspace(0.0, 60.0, 6001)
    tn = simulate_newton_euler(
        "contensou", from_euler_state(_through_upright_start(lam), lam), params, t, rtol=1e-13, atol=1e-14
    )
    assert tn.stop_reason == "reached end"
    theta = tn.theta
    assert theta.min() < 2e-3
    # it passes close to the vertical repeatedly (a swing through theta = 0 reverses the line of nodes)
    close = theta < 0.02
    assert np.count_nonzero(np.diff(close.astype(int)) == 1) >= 3
    assert theta.max() > 0.05
    for q in (tn.energy, tn.u, tn.upsilon):
        assert np.max(np.abs(q - q[0])) / max(abs(q[0]), 1.0) < 1e-9
    assert np.abs(np.linalg.norm(tn.x[:, 4:8], axis=1) - 1).max() < 1e-10


@pytest.mark.parametrize("model", MODELS)
def test_newton_euler_with_friction_near_upright(model):
    """A spinning top started 1e-3 from upright, with friction: no singularity, energy balance by the power."""
    lam = 1.5
    params = TopParameters(lam, eps=0.05)
    x0 = from_euler_state(_through_upright_start(lam, omega_x=0.2), lam)
    x0[2:4] = [0.01, 0.0]
    t = np.linspace(0.0, 20.0, 2001)
    tn = simulate_newton_euler(model, x0, params, t, rtol=1e-12, atol=1e-13)
    assert tn.stop_reason == "reached end"
    assert tn.theta.min() < 5e-3
    ne = newton_euler_model(model)
    power = np.array(ne.power.map(len(t))(tn.x.T, params.vector(), DELTA)).ravel()
    # Simpson's rule on the fine grid: dE = integral of the friction power
    work = np.concatenate([[0.0], np.cumsum((power[:-2:2] + 4 * power[1:-1:2] + power[2::2]) * (t[2] - t[0]) / 6)])
    assert np.abs(tn.energy[::2] - tn.energy[0] - work).max() < 1e-6
    assert tn.energy[0] - tn.energy[-1] > 1e-3
