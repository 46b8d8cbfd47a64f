"""When does a dry (Coulomb) top stop sliding for good?  The friction a rolling motion needs, against the cone.

A rolling top (contact point at rest) is held by a horizontal contact force F_req that the motion itself
dictates.  Coulomb friction can supply it only inside the cone |F| <= eps N, i.e. with the friction traction per
unit normal force f of `model/friction.py`, |f_req| <= 1.  We call

    stick ratio  chi(x) = |f_req(x)|,  f_req: the traction that makes d v_P/dt = 0 at the state x,

computed from the Newton-Euler equations with the contact point held at rest (`rolling_expressions` of
`tippe_bif.model.newton_euler`: a linear system for the contact force, solved exactly).  chi
scales like 1/eps.  A Coulomb top whose slip reaches zero where chi < 1 rolls on and, rolling being conservative
(no slip, no friction work, E and Jellett's L constant), keeps rolling as long as chi stays below 1 along the
rolling motion.  `rolling_motion` integrates that motion (the full equations with f = f_req(x), the contact held
at rest) so that the criterion can be evaluated from a launch, see docs/theory.md ("Why a dry top stops sliding").
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.analysis.inversion import initial_state
from tippe_bif.defaults import SEED_TOP
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.newton_euler import (
    OMEGA,
    QUATERNION,
    rolling_expressions,
    rotation_matrices,
    slip_expression,
    symbols,
)
from tippe_bif.model.parameters import TopParameters, takes_top


@lru_cache(maxsize=1)
def _functions():
    x, p, _delta = symbols()
    # d v_P/dt = 0 exactly (no constraint stabilisation) for the traction; the stabilised field for the motion
    _, _, f_req = rolling_expressions(x, p, stabilisation=0.0)
    rolling_rhs, _, _ = rolling_expressions(x, p)
    f_req_fn = ca.Function("f_req", [x, p], [f_req], ["x", "p"], ["f_req"])
    return f_req_fn, ca.Function("slip", [x, p], [slip_expression(x, p)]), {"x": x, "p": p, "ode": rolling_rhs}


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


def launch_stick_ratio(
    *, lam, spin, tilt, alpha=SEED_TOP["alpha"], mu=SEED_TOP["mu"], eps=SEED_TOP["eps"], periods=20
) -> float:
    """Largest chi along the rolling motion from the launch attitude and spin, over `periods` nutation periods.

    The criterion of docs/theory.md: below 1, a Coulomb top launched there stops sliding and rolls on; above 1
    the rolling motion leaves the friction cone and the top keeps (or restarts) sliding.
    """
    if not eps > 0:
        raise AnalysisError(f"eps must be > 0 for a stick ratio; got {eps!r}", "eps")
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


def gyroscopic_contact_inverse_mass(lam: float, alpha: float, mu: float) -> float:
    """K_g = (1/mu + (1 - alpha)/lam)/alpha: the slip deceleration per unit traction of a FAST top near upright.

    With angular momentum ~ lam n e_zeta a friction torque tau = r_GP x F/alpha (lever 1 - alpha below G) does not
    spin the body up about a transverse axis as it does a top at rest (`contact_inverse_mass`, lever counted twice):
    it tilts the axis, d e_zeta/dt = tau_perp/(lam n), and the spin's share of the slip, n e_zeta x r_GP, changes at
    (1 - alpha) F/(lam alpha).  The launch slide then lasts about v0/(eps K_g) once it is longer than a nutation period
    2 pi/(lam n) (the time the gyroscopic response takes to set in).  K_g > K iff lam (1 - alpha) < 1: inside the
    range where upright spinning can lose stability the fast slide is shorter than v0/(eps K), beyond it longer.
    """
    return (1 / mu + (1 - alpha) / lam) / alpha


def slide_end(
    *, lam, spin, tilt, alpha=SEED_TOP["alpha"], mu=SEED_TOP["mu"], eps=SEED_TOP["eps"], periods=20
) -> tuple[float, float]:
    """(chi_slide, theta_roll) of the rolling motion a Coulomb top enters when its launch slide ends.

    The slide is integrated with the exact dry law (stick-slip, `tippe_bif.analysis.stick_slip`) up to
    3 t_slide + 4 nutation periods, t_slide = v0/(eps K) with v0 = spin sin(tilt) (`contact_inverse_mass`); from the
    first output inside the first stick phase the rolling motion is followed for `periods` nutation periods.
    chi_slide: its largest chi (inf if the slide does not end in that time); theta_roll: its mean tilt (rad, NaN if
    the slide does not end) -- the slide moves the axis (towards upright), so this, not the launch tilt, is where a
    top whose slip dies for good stays.
    """
    from tippe_bif.analysis.simulation import simulate_newton_euler

    if not eps > 0:
        raise AnalysisError(f"eps must be > 0 for a stick ratio; got {eps!r}", "eps")
    params = TopParameters(lam=lam, alpha=alpha, mu=mu, eps=eps)
    period = 2 * np.pi / max(lam * abs(spin), 1.0)
    t_slide = abs(spin) * np.sin(tilt) / (eps * contact_inverse_mass(alpha, mu))
    grid = np.linspace(0.0, 3 * t_slide + 4 * period, 2001)
    seg = simulate_newton_euler("dry", initial_state(float(spin), float(tilt)), params, grid)
    sticks = [ph for ph in seg.phases if ph.kind == "stick"]
    inside = np.flatnonzero(seg.t > sticks[0].start) if sticks else np.array([], dtype=int)
    if not inside.size:
        return float("inf"), float("nan")
    roll = rolling_motion(seg.x[inside[0]], params, np.linspace(0.0, periods * period, 40 * periods + 1))
    e_z = rotation_matrices(roll[:, 4:8])[:, 2, 2]
    return float(stick_ratio(roll, params).max()), float(np.mean(np.arccos(np.clip(e_z, -1.0, 1.0))))


@takes_top
@honour_interrupts()
def slide_stick_ratio(*, lam, spin, tilt, alpha, mu, eps, periods=20) -> float:
    """chi of the rolling motion a Coulomb top enters when its launch slide ends (`slide_end`); inf if the slide
    does not end.  Below 1: the slip dies for good; above 1 (or inf) the top keeps (or restarts) sliding."""
    return slide_end(lam=lam, spin=spin, tilt=tilt, alpha=alpha, mu=mu, eps=eps, periods=periods)[0]


__all__ = [
    "required_traction",
    "stick_ratio",
    "rolling_launch",
    "rolling_motion",
    "launch_stick_ratio",
    "slide_stick_ratio",
    "slide_end",
    "contact_inverse_mass",
    "gyroscopic_contact_inverse_mass",
]
