"""When does a dry (Coulomb) top stop sliding for good?  The friction a rolling motion needs, against the cone.

A rolling top (contact point at rest) is held by a horizontal contact force F_req that the motion itself
dictates.  Coulomb friction can supply it only inside the cone |F| <= eps N, i.e. with the friction traction per
unit normal force f of `model/friction.py`, |f_req| <= 1.  We call

    stick ratio  chi(x) = |f_req(x)|,  f_req: the traction that makes d v_P/dt = 0 at the state x,

computed from the Newton-Euler right-hand side with the traction replaced by a free symbol (the equations are
rational in it through N; a few symbolic Newton steps from the N-frozen linear solution make it exact).  chi
scales like 1/eps.  A Coulomb top whose slip reaches zero where chi < 1 rolls on and, rolling being conservative
(no slip, no friction work, E and Jellett's L constant), keeps rolling as long as chi stays below 1 along the
rolling motion.  `rolling_motion` integrates that motion (the full equations with f = f_req(x), the contact held
at rest) so that the criterion can be evaluated from a launch, see docs/theory.md ("Why a dry top stops sliding").
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from tippe_bif.analysis.inversion import initial_state
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.friction import FrictionLaw
from tippe_bif.model.newton_euler import OMEGA, QUATERNION, rhs_expressions, rotation_matrices, symbols, symmetry_axis
from tippe_bif.model.parameters import TopParameters, takes_top

NEWTON_STEPS = 4


def _free_traction_law(f):
    def traction(slip_x, slip_y, spin, rho, delta):
        return f[0], f[1], 0 * spin

    return FrictionLaw("prescribed", "prescribed traction", traction, has_pivot_torque=False)


@lru_cache(maxsize=1)
def _functions():
    x, p, delta = symbols()
    f = ca.SX.sym("f", 2)
    rhs, _normal, _power = rhs_expressions(_free_traction_law(f), x, p, delta)
    alpha = p[1]
    e_zeta = symmetry_axis(x[QUATERNION])
    omega = x[OMEGA]
    v_gz = -alpha * ca.cross(omega, e_zeta)[2]
    v_g = ca.vertcat(x[2], x[3], v_gz)
    slip = (v_g + ca.cross(omega, alpha * e_zeta - ca.DM([0.0, 0.0, 1.0])))[:2]
    slip_rate = ca.mtimes(ca.jacobian(slip, x), rhs)  # d v_P/dt at (x, f)
    g_of_f = ca.Function("g", [x, p, f], [slip_rate, ca.jacobian(slip_rate, f)])
    fk = ca.SX.zeros(2)
    for _ in range(NEWTON_STEPS):
        g, dg = g_of_f(x, p, fk)
        fk = fk - ca.solve(dg, g)
    f_req = ca.Function("f_req", [x, p], [fk], ["x", "p"], ["f_req"])
    rolling_rhs = ca.substitute(rhs, f, fk)
    return f_req, ca.Function("slip", [x, p], [slip]), {"x": x, "p": p, "ode": ca.substitute(rolling_rhs, delta, 0)}


def required_traction(states, params: TopParameters) -> np.ndarray:
    """(n, 2) traction per unit normal force that rolling (d v_P/dt = 0) needs at each Newton-Euler state."""
    f_req, _, _ = _functions()
    xs = np.atleast_2d(np.asarray(states, dtype=float))
    return np.array(f_req.map(len(xs))(xs.T, params.vector())).T


def stick_ratio(states, params: TopParameters) -> np.ndarray:
    """chi = |f_req| at each state: rolling there is admissible for Coulomb friction iff chi <= 1."""
    return np.hypot(*required_traction(states, params).T)


def rolling_launch(spin: float, tilt: float, params: TopParameters) -> np.ndarray:
    """The launch of `invert`/`outcome` (attitude, omega = spin e_zeta) with V_G chosen so that P is at rest."""
    x = initial_state(float(spin), float(tilt))
    e_zeta = rotation_matrices(x[QUATERNION])[:, 2]
    v_p_rot = np.cross(x[OMEGA], params.alpha * e_zeta - np.array([0.0, 0.0, 1.0]))
    x[2:4] = -v_p_rot[:2]
    return x


def rolling_motion(x0, params: TopParameters, t_grid, *, rtol=1e-10, atol=1e-11) -> np.ndarray:
    """States of the rolling (no-slip) motion from x0 (which must roll: v_P = 0) on t_grid, by CVODES."""
    _, _, dae = _functions()
    t_grid = np.asarray(t_grid, dtype=float)
    integ = ca.integrator(
        "rolling", "cvodes", dae, float(t_grid[0]), list(t_grid[1:]), {"abstol": atol, "reltol": rtol}
    )
    out = np.array(integ(x0=x0, p=params.vector())["xf"]).T
    return np.vstack([x0, out])


def launch_stick_ratio(*, lam, spin, tilt, alpha=0.2, mu=2.25, eps=0.05, periods=20) -> float:
    """Largest chi along the rolling motion from the launch attitude and spin, over `periods` nutation periods.

    The criterion of docs/theory.md: below 1, a Coulomb top launched there stops sliding and rolls on; above 1
    the rolling motion leaves the friction cone and the top keeps (or restarts) sliding.
    """
    if not eps > 0:
        raise ValueError(f"eps must be > 0 for a stick ratio; got {eps!r}")
    params = TopParameters(lam=lam, alpha=alpha, mu=mu, eps=eps)
    period = 2 * np.pi / max(lam * abs(spin), 1.0)
    grid = np.linspace(0.0, periods * period, 40 * periods + 1)
    return float(stick_ratio(rolling_motion(rolling_launch(spin, tilt, params), params, grid), params).max())


def contact_inverse_mass(alpha: float, mu: float) -> float:
    """K = (1/mu + (1 - alpha)^2)/alpha: the slip deceleration per unit traction of a top near upright.

    A horizontal contact force eps N f changes V_G at eps N f/(mu alpha) and, through its lever 1 - alpha about G,
    the rotation at eps N f (1 - alpha)/alpha (unit transverse inertia); both move P, so a Coulomb slip v0 is killed
    in about t_slide = v0/(eps K) (gyroscopic coupling aside).
    """
    return (1 / mu + (1 - alpha) ** 2) / alpha


@takes_top
@honour_interrupts()
def slide_stick_ratio(*, lam, spin, tilt, alpha, mu, eps, periods=20, slip_dead=1e-4) -> float:
    """chi of the rolling motion a Coulomb top enters when its launch slide ends; inf if the slide does not end.

    The slide is integrated with the dry law (delta = 1e-6) up to 3 t_slide + 4 nutation periods, t_slide =
    v0/(eps K) with v0 = spin sin(tilt) (`contact_inverse_mass`); where the slip first falls below `slip_dead` the
    state is put exactly on the no-slip set (V_G adjusted) and the rolling motion from there is followed for
    `periods` nutation periods.  Below 1: the slip dies for good; above 1 (or inf) the top keeps sliding.
    """
    from tippe_bif.analysis.inversion import contact_slip
    from tippe_bif.analysis.simulation import simulate_newton_euler

    if not eps > 0:
        raise ValueError(f"eps must be > 0 for a stick ratio; got {eps!r}")
    params = TopParameters(lam=lam, alpha=alpha, mu=mu, eps=eps)
    period = 2 * np.pi / max(lam * abs(spin), 1.0)
    t_slide = abs(spin) * np.sin(tilt) / (eps * contact_inverse_mass(alpha, mu))
    grid = np.linspace(0.0, 3 * t_slide + 4 * period, 2001)
    seg = simulate_newton_euler("dry", initial_state(float(spin), float(tilt)), params, grid, delta=1e-6)
    slip = contact_slip(seg, alpha)
    dead = np.flatnonzero(slip < slip_dead)
    if not dead.size:
        return float("inf")
    x0 = np.array(seg.x[dead[0]], dtype=float)
    e_zeta = rotation_matrices(x0[QUATERNION])[:, 2]
    x0[2:4] = -np.cross(x0[OMEGA], alpha * e_zeta - np.array([0.0, 0.0, 1.0]))[:2]
    roll = rolling_motion(x0, params, np.linspace(0.0, periods * period, 40 * periods + 1))
    return float(stick_ratio(roll, params).max())


__all__ = [
    "required_traction",
    "stick_ratio",
    "rolling_launch",
    "rolling_motion",
    "launch_stick_ratio",
    "slide_stick_ratio",
    "contact_inverse_mass",
]
