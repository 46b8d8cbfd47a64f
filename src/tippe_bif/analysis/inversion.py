"""Does a fast-spinning tippe top turn over?  A full Newton-Euler simulation from near upright, and its verdict.

The top starts tilted by `tilt` from the upright attitude (centre of mass below the geometric centre),
spinning about its symmetry axis, V_G = 0 horizontally (the vertical velocity of G and the slip of P follow
from the contact constraint).  We integrate the space-frame Newton-Euler equations, which have no
singularity at theta = 0 or pi, so the run goes straight through the vertical attitudes.

Verdict: `inverted` iff theta passed pi/2 and its mean over the last `final_fraction` of the run (by default
the run stops once theta has stayed near pi for a window, see `invert`) exceeds
`inverted_theta` (2.8 rad); `t_half` is the first time theta > pi/2 (whether or not the top stayed over) and
`time_to_invert` is that time for an inverted top only (None otherwise).  A lost contact (N <= 0) stops
the run and is recorded in `stop_reason` (such a run is not counted as inverted).

`tippe_bif.outcome` asks a different question of the same kind of run (where does the top END, after the motion
has settled: upright, tilted or inverted); a top that rises past pi/2 and falls back is `inverted=False` here
with a `t_half`, and "upright" or "tilted" there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tippe_bif.analysis.simulation import NewtonEulerTrajectory, simulate_newton_euler
from tippe_bif.analysis.vertical import vertical_thresholds
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.newton_euler import quaternion_from_euler, rotation_matrices
from tippe_bif.model.parameters import TopParameters, takes_top

INVERTED_THETA = 2.8
FALLBACK_SPIN = 10.0


@dataclass(frozen=True, repr=False)
class InversionResult:
    """What `invert` found (times dimensionless, tau = t / T; angles in rad).

    model, lam, spin, eps   the run's friction law, C/A, launch spin and friction constant
    t, theta, energy, jellett, normal, slip   time series on the output grid: time, the tilt theta of the symmetry
                axis from the vertical, energy E, Jellett's L, the normal force N (units m g) and |v_P|, the
                sliding speed of the contact point
    inverted    the top turned over and stayed: theta passed pi/2 and its mean over the run's end > inverted_theta
    t_half      the first time theta > pi/2, None if it never got there
    time_to_invert   t_half for an inverted top, None otherwise (never a time for a top that did not invert)
    final_theta the mean of theta over the last `final_fraction` of the run; max_theta its maximum
    stop_reason "reached end", or why the integration stopped (e.g. a lost contact)
    trajectory  the full Newton-Euler trajectory
    """

    model: str
    lam: float
    spin: float
    eps: float
    t: np.ndarray
    theta: np.ndarray
    energy: np.ndarray
    jellett: np.ndarray
    normal: np.ndarray
    slip: np.ndarray  # |v_P|, the sliding speed of the contact point
    inverted: bool
    t_half: float | None
    time_to_invert: float | None
    final_theta: float  # mean of theta over the last `final_fraction` of the run
    max_theta: float
    stop_reason: str
    trajectory: NewtonEulerTrajectory

    def __repr__(self) -> str:
        when = f", t_half={self.t_half:.6g}" if self.t_half is not None else ""
        return (
            f"InversionResult({self.model!r}, lam={self.lam:g}, spin={self.spin:.6g}, eps={self.eps:g}, "
            f"inverted={self.inverted}{when}, final_theta={self.final_theta:.4g}, max_theta={self.max_theta:.4g}, "
            f"{len(self.t)} samples to t={self.t[-1]:.6g}, stop_reason={self.stop_reason!r})"
        )


@takes_top
def default_spin(model, *, lam, alpha, mu, rho, eps) -> float:
    """A spin fast enough to turn the top over if it can, from the vertical thresholds (viscous values).

    3x the upright threshold, raised if needed so that the spin left after inversion is 1.5x the inverted
    threshold: Jellett's L = lam n (1 - alpha) upright = lam n' (1 + alpha) inverted gives
    n' = n (1 - alpha)/(1 + alpha), and 3x the upright threshold alone leaves the inverted state unstable for
    lam = 0.9 (n' = 3.0 < 4.24).  FALLBACK_SPIN where neither threshold exists.
    """
    th = vertical_thresholds("viscous", lam=lam, alpha=alpha, mu=mu, rho=rho, eps=eps)
    cands = []
    if th["upright"]:
        cands.append(3.0 * th["upright"])
    if th["inverted"]:
        cands.append(1.5 * th["inverted"] * (1 + alpha) / (1 - alpha))
    return max(cands) if cands else FALLBACK_SPIN


def initial_state(spin, tilt, position=(0.0, 0.0)) -> np.ndarray:
    """Newton-Euler state: tilted by `tilt` about X from upright, omega = spin e_zeta, horizontal V_G = 0."""
    q = quaternion_from_euler(tilt, 0.0, 0.0)
    e_zeta = rotation_matrices(q)[:, 2]
    return np.concatenate([[position[0], position[1], 0.0, 0.0], q, spin * e_zeta])


def contact_slip(traj: NewtonEulerTrajectory, alpha) -> np.ndarray:
    """|v_P| along a trajectory, v_P = v_G + omega x (alpha e_zeta - e_Z), V_GZ from the contact constraint."""
    e_zeta = traj.e_zeta
    omega = traj.x[:, 8:11]
    v_g = np.column_stack([traj.x[:, 2], traj.x[:, 3], -alpha * np.cross(omega, e_zeta)[:, 2]])
    v_p = v_g + np.cross(omega, alpha * e_zeta - np.array([0.0, 0.0, 1.0]))
    return np.hypot(v_p[:, 0], v_p[:, 1])


def _simulate_segments(law, params, x0, t_grid, delta, rtol, atol, stop_when_inverted, inverted_theta, hold):
    if not stop_when_inverted:
        return simulate_newton_euler(law, x0, params, t_grid, delta=delta, rtol=rtol, atol=atol)
    if hold is None:
        hold = 2.0 / params.eps if params.eps > 0 else t_grid[-1]
    per = max(2, int(round(hold / (t_grid[1] - t_grid[0]))))
    parts: list[NewtonEulerTrajectory] = []
    i = 0
    while i < len(t_grid) - 1:
        j = min(i + per, len(t_grid) - 1)
        seg = simulate_newton_euler(law, x0, params, t_grid[i : j + 1], delta=delta, rtol=rtol, atol=atol)
        parts.append(seg if not parts else _drop_first(seg))
        th = seg.theta
        if seg.stop_reason != "reached end":
            break
        x0 = seg.x[-1]
        i = j
        if th.min() > np.pi / 2 and th.mean() > inverted_theta:
            break
    return _concatenate(parts)


def _drop_first(seg: NewtonEulerTrajectory) -> NewtonEulerTrajectory:
    return NewtonEulerTrajectory(
        seg.t[1:],
        seg.x[1:],
        seg.energy[1:],
        seg.u[1:],
        seg.upsilon[1:],
        seg.jellett[1:],
        seg.normal[1:],
        seg.stop_reason,
        seg.params,
        seg.phases,
    )


def _concatenate(parts) -> NewtonEulerTrajectory:
    from tippe_bif.analysis.stick_slip import join_phases

    cat = lambda name: np.concatenate([getattr(p, name) for p in parts])  # noqa: E731
    phases: tuple = ()
    for part in parts:
        phases = join_phases(phases, part.phases)
    return NewtonEulerTrajectory(
        cat("t"),
        cat("x"),
        cat("energy"),
        cat("u"),
        cat("upsilon"),
        cat("jellett"),
        cat("normal"),
        parts[-1].stop_reason,
        parts[-1].params,
        phases,
    )


@takes_top
@honour_interrupts()
def invert(
    model,
    *,
    lam,
    spin=None,
    alpha,
    mu,
    rho,
    eps,
    tilt=0.05,
    t_max=None,
    n_out=2001,
    delta=None,
    rtol=1e-9,
    atol=1e-10,
    final_fraction=0.1,
    inverted_theta=INVERTED_THETA,
    stop_when_inverted=True,
    hold=None,
) -> InversionResult:
    """Simulate a fast-spinning top from near upright and say whether (and when) it turned over.

    spin: axial angular velocity (units sqrt(mga/A)); None = `default_spin`.  t_max: None = 30/eps (the
    inversion is driven by friction, its time scales like 1/eps).  The time series (theta from e_zeta.e_Z,
    energy, Jellett's L, N) are on a uniform grid of n_out points.

    stop_when_inverted: the run is cut into windows of `hold` time units (None = 2/eps) and stops after the
    first window in which theta stayed above pi/2 with mean > inverted_theta.  Without it a Contensou top,
    whose spin the pivot torque keeps slowing down, is seen to fall back once the spin drops below the
    inverted threshold -- a real effect, but not the question "does it turn over".

    delta: None = exact (dry friction: stick-slip with located events, the phase log in `trajectory.phases`; see
    `tippe_bif.analysis.stick_slip`); a number = the dry law regularised at that delta.
    """
    law = get_friction_law(model)
    params = TopParameters(lam=lam, alpha=alpha, mu=mu, rho=rho, eps=eps)
    if spin is None:
        spin = default_spin(law.name, lam=lam, alpha=alpha, mu=mu, rho=rho, eps=eps)
    if t_max is None:
        t_max = 30.0 / eps if eps > 0 else 100.0
    t_grid = np.linspace(0.0, float(t_max), int(n_out))
    traj = _simulate_segments(
        law,
        params,
        initial_state(float(spin), float(tilt)),
        t_grid,
        delta,
        rtol,
        atol,
        stop_when_inverted,
        inverted_theta,
        hold,
    )
    theta = traj.theta
    above = np.flatnonzero(theta > np.pi / 2)
    t_half = float(traj.t[above[0]]) if above.size else None
    tail = theta[int((1.0 - final_fraction) * len(theta)) :] if len(theta) > 1 else theta
    final_theta = float(np.mean(tail))
    finished = traj.stop_reason == "reached end"
    inverted = bool(finished and above.size and final_theta > inverted_theta)
    return InversionResult(
        model=law.name,
        lam=float(lam),
        spin=float(spin),
        eps=float(eps),
        t=traj.t,
        theta=theta,
        energy=traj.energy,
        jellett=traj.jellett,
        normal=traj.normal,
        slip=contact_slip(traj, alpha),
        inverted=inverted,
        t_half=t_half,
        time_to_invert=t_half if inverted else None,
        final_theta=final_theta,
        max_theta=float(np.max(theta)),
        stop_reason=traj.stop_reason,
        trajectory=traj,
    )


__all__ = ["InversionResult", "invert", "contact_slip", "initial_state", "default_spin", "INVERTED_THETA"]
