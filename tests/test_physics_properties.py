"""Property tests of the physics over random tops (alpha, mu, rho, lam): checked from outside the averaged code.

* Jellett's integral L: the full equations conserve it under viscous and dry friction (no torque about the
  contact normal), and the averaged drift of (W, Theta) moves along its level curves, with L written here in
  closed form, L = upsilon - alpha u, u = W cos Theta - 1/W, upsilon = W - cos Theta / W (the seed's (3.5)).
* The mirror W -> -W: reflecting the motion in the vertical plane through the symmetry axis keeps theta and
  Omega_x and flips Omega_y, Omega_z (a regular precession's W); the full motions from mirrored starts have the
  same theta(t), and the averaged rates are odd (W, U, L, L_rate) or even (theta, c, omega0) in W.
* eps: the friction part of the full equations is eps times a smooth function of eps (not exactly linear: the
  normal force, found from the contact constraint, feels the friction torque), so g(eps) = (rhs(eps) - rhs(0))/eps
  has a finite limit, approached linearly: g(e) - g(e/2) = 2 (g(e/2) - g(e/4)) + O(e^2); that limit, per unit
  eps, is what the averaged rates describe.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import tippe_bif as tb
from tippe_bif.model.equations import full_model
from tippe_bif.model.friction import DEFAULT_SLIP_REGULARISATION

tops = st.fixed_dictionaries(
    {
        "alpha": st.floats(0.05, 0.5),
        "mu": st.floats(0.8, 6.0),
        "rho": st.floats(0.0, 0.2),
        "lam": st.floats(0.4, 1.8),
    }
)
precessions = st.tuples(
    st.floats(0.4, 3.0) | st.floats(-3.0, -0.4),  # W, away from the singular W = 0
    st.floats(0.3, math.pi - 0.3),  # Theta, away from the vertical states
)
PROPERTY = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def jellett_closed_form(W, theta, alpha):
    u = W * np.cos(theta) - 1.0 / W
    upsilon = W - np.cos(theta) / W
    return upsilon - alpha * u


@PROPERTY
@given(top=tops, start=precessions, law=st.sampled_from(["viscous", "dry"]))
def test_jellett_is_conserved_by_the_full_motion_and_by_the_averaged_drift(top, start, law):
    W, theta = start
    params = tb.TopParameters(**top, eps=0.05)
    # the full equations, from the precession with a small nutation velocity, for a few time units
    x0 = tb.regular_precession_state(W, theta, top["lam"], omega_x=0.05)
    traj = tb.simulate(law, x0, params, np.linspace(0.0, 3.0, 31), rtol=1e-11, atol=1e-12)
    scale = max(1.0, float(np.max(np.abs(traj.jellett))))
    assert np.ptp(traj.jellett) < 1e-8 * scale, (law, top, start)
    # the averaged drift, against the closed form of L and its gradient (central differences of the closed form)
    r = tb.averaged_rates(law, W, theta, top=params)
    if not (np.isfinite(r.W) and np.isfinite(r.theta)):  # dry friction: undefined on U = 0 (a sliding set)
        return
    assert abs(r.L - jellett_closed_form(W, theta, top["alpha"])) < 1e-12 * max(1.0, abs(r.L))
    h = 1e-6
    dL_dW = (jellett_closed_form(W + h, theta, top["alpha"]) - jellett_closed_form(W - h, theta, top["alpha"])) / (
        2 * h
    )
    dL_dT = (jellett_closed_form(W, theta + h, top["alpha"]) - jellett_closed_form(W, theta - h, top["alpha"])) / (
        2 * h
    )
    along = dL_dW * r.W + dL_dT * r.theta
    assert abs(along) < 1e-7 * max(1.0, abs(dL_dW * r.W), abs(dL_dT * r.theta)), (law, top, start, along)
    assert abs(r.L_rate) < 1e-12 * max(1.0, abs(r.W), abs(r.theta))


def mirrored(x):
    """The reflection in the vertical plane through the symmetry axis (psi = 0: the line of nodes is along X):
    Omega_x, theta, V_GY kept; Omega_y, Omega_z, psi, phi and V_GX flipped."""
    vx, vy, ox, oy, oz, th, psi, phi = x
    return [-vx, vy, ox, -oy, -oz, th, -psi, -phi]


@PROPERTY
@given(top=tops, start=precessions, law=st.sampled_from(["viscous", "dry", "contensou"]))
def test_the_mirror_W_to_minus_W_in_the_full_and_the_averaged_motion(top, start, law):
    W, theta = start
    params = tb.TopParameters(**top, eps=0.05)
    x0 = tb.regular_precession_state(W, theta, top["lam"], omega_x=0.03, v_g=(0.01, -0.02))
    assert mirrored(x0)[3:5] == tb.regular_precession_state(-W, theta, top["lam"])[3:5]
    t = np.linspace(0.0, 2.0, 21)
    a = tb.simulate(law, x0, params, t, rtol=1e-11, atol=1e-12)
    b = tb.simulate(law, mirrored(x0), params, t, rtol=1e-11, atol=1e-12)
    assert len(a.t) == len(b.t) == len(t)
    assert np.max(np.abs(np.array([mirrored(x) for x in a.x]) - b.x)) < 1e-7, (law, top, start)
    assert np.max(np.abs(a.jellett + b.jellett)) < 1e-8 * max(1.0, float(np.max(np.abs(a.jellett))))
    ra = tb.averaged_rates(law, W, theta, top=params)
    rb = tb.averaged_rates(law, -W, theta, top=params)
    for k in ("W", "U", "L", "L_rate"):
        assert np.array_equal(ra[k], -rb[k], equal_nan=True) or abs(ra[k] + rb[k]) < 1e-12 * max(1, abs(ra[k]))
    for k in ("theta", "c", "omega0"):
        assert np.array_equal(ra[k], rb[k], equal_nan=True) or abs(ra[k] - rb[k]) < 1e-12 * max(1, abs(ra[k]))


states = st.tuples(
    st.floats(-1, 1),
    st.floats(-1, 1),  # V_G
    st.floats(-2, 2),
    st.floats(-3, 3),
    st.floats(-5, 5),  # Omega
    st.floats(0.2, math.pi - 0.2),  # theta
    st.floats(-math.pi, math.pi),
    st.floats(-math.pi, math.pi),  # psi, phi
)


@settings(max_examples=40, deadline=None)
@given(top=tops, x=states, eps=st.floats(1e-3, 0.02), law=st.sampled_from(["viscous", "dry", "contensou"]))
def test_the_full_equations_are_first_order_in_eps(top, x, eps, law):
    rhs = full_model(law).rhs
    p = tb.TopParameters(**top, eps=0.0).vector()

    def at(e):
        return np.array(rhs(list(x), p[:4] + [e], DEFAULT_SLIP_REGULARISATION)).ravel()

    f0 = at(0.0)

    def per_eps(e):
        return (at(e) - f0) / e

    g1, g2, g4 = per_eps(eps), per_eps(eps / 2), per_eps(eps / 4)
    assume(np.max(np.abs(g4)) > 1e-6)  # the contact point slides: friction acts (a state at rest has none)
    d1, d2 = g1 - g2, g2 - g4
    size = float(np.max(np.abs(g4)))
    # rounding: rhs(e) - rhs(0) loses the digits of rhs(0) (gravity, gyroscopic terms of order 1), divided by e/4
    noise = 64 * np.finfo(float).eps * max(1.0, float(np.max(np.abs(f0)))) / (eps / 4)
    assert np.max(np.abs(d1)) < 0.1 * size + noise, (law, top, x, eps)  # g is nearly constant: first order in eps
    assert np.max(np.abs(d1 - 2 * d2)) < 0.05 * np.max(np.abs(d1)) + 1e-9 * size + noise, (law, top, x, eps)
