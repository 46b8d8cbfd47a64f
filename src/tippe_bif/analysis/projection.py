"""Projection of a full motion onto the slow variables (W, Theta, nutation amplitude).

From a state: (u, upsilon) give the reference precession (W, Theta) by inverting (3.6), the branch chosen by
continuity along the trajectory; the rotational energy minus the energy of that precession is the
nutation energy h, from which every amplitude measure follows.  Fitted slow rates of a full simulation
(sampled once per nutation period, at the same phase, so that the fast oscillation drops out) are what
the averaged fields are checked against.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.model.evolutionary import precession_from_momenta, precession_quantities, top_symbols

_PQ_FN = None


def _precession_fn():
    global _PQ_FN
    if _PQ_FN is None:
        W, T, p = top_symbols()
        pq = precession_quantities(W, T, p)
        _PQ_FN = ca.Function("pq", [W, T, p], [pq.omega0_sq, pq.V2, pq.mass])
    return _PQ_FN


@dataclass
class SlowTrajectory:
    t: np.ndarray
    W: np.ndarray
    theta: np.ndarray
    h: np.ndarray  # nutation energy
    amplitude: dict  # measure name -> array ("paper", "theta", "energy", "action")
    jellett: np.ndarray


def nutation_energy(theta, omega_x, u, ups, W, Theta, lam, alpha, mu):
    """h = (1/2) m(theta) Omega_x^2 + V(theta; u, ups) - V(Theta; u, ups)."""

    def V(a):
        return (ups - u * np.cos(a)) ** 2 / (2 * np.sin(a) ** 2) + u**2 / (2 * lam) - np.cos(a)

    m = 1 + mu * alpha**2 * np.sin(theta) ** 2
    return 0.5 * m * omega_x**2 + V(theta) - V(Theta)


def project(traj, W_guess: float) -> SlowTrajectory:
    """Slow variables along a Trajectory from tippe_bif.analysis.simulation.simulate."""
    p = traj.params
    lam, alpha, mu = p["lam"], p["alpha"], p["mu"]
    Ws, Ts = np.empty(len(traj.t)), np.empty(len(traj.t))
    guess = W_guess
    for i, (u, ups) in enumerate(zip(traj.u, traj.upsilon)):
        sol = precession_from_momenta(float(u), float(ups), guess)
        if sol is None:
            Ws[i:], Ts[i:] = np.nan, np.nan
            break
        Ws[i], Ts[i] = sol
        guess = sol[0]
    theta, om_x = traj.column("theta"), traj.column("Omega_x")
    h = nutation_energy(theta, om_x, traj.u, traj.upsilon, Ws, Ts, lam, alpha, mu)
    fn = _precession_fn().map(len(Ws))
    w2, V2, _m = (np.array(v).ravel() for v in fn(Ws[None, :], Ts[None, :], [lam, alpha, mu, p["rho"]]))
    h = np.maximum(h, 0.0)
    amp = {
        "energy": h,
        "paper": np.sqrt(2 * h / w2),
        "theta": np.sqrt(2 * h / V2),
        "action": h / np.sqrt(w2),
    }
    return SlowTrajectory(traj.t, Ws, Ts, h, amp, traj.jellett)


def stroboscopic_samples(t: np.ndarray, omega_x: np.ndarray, *series: np.ndarray):
    """Values of each series at the downward zero crossings of Omega_x (theta at a maximum), one per period.

    The crossing time and the values there are linearly interpolated between the two samples around it, so
    that every sample sits at the same nutation phase: a sample taken at the first grid point after the
    crossing would wander in phase, and the O(eps c) oscillation of h would leak into the fitted slope.
    """
    k = np.nonzero((omega_x[:-1] > 0) & (omega_x[1:] <= 0))[0]
    frac = omega_x[k] / (omega_x[k] - omega_x[k + 1])
    interp = lambda y: y[k] + frac * (y[k + 1] - y[k])  # noqa: E731
    return (interp(t),) + tuple(interp(y) for y in series)


def fitted_initial_rate(t: np.ndarray, y: np.ndarray) -> float:
    """d y/dt at t[0] from a quadratic least-squares fit (the slope of a drifting rate, taken at the start)."""
    tt = t - t[0]
    coef = np.polyfit(tt, y, 2)
    return float(coef[1])


def measured_slow_rates(traj, W0: float, eps: float) -> dict:
    """The slow rates (divided by eps) of a full simulation at its start, from once-per-period samples.

    Returns "W", "theta", and for each amplitude measure "c_<name>" = (1/a) da/dt / eps.
    """
    slow = project(traj, W0)
    names = list(slow.amplitude)
    t, W, theta, *logs = stroboscopic_samples(
        traj.t, traj.column("Omega_x"), slow.W, slow.theta, *(np.log(slow.amplitude[n]) for n in names)
    )
    if len(t) < 8:
        raise AnalysisError("too few nutation periods in the simulation to fit slow rates")
    out = {"W": fitted_initial_rate(t, W) / eps, "theta": fitted_initial_rate(t, theta) / eps}
    for name, y in zip(names, logs):
        out[f"c_{name}"] = fitted_initial_rate(t, y) / eps
    return out


def slow_state(x, params: dict, W_guess: float | None = None) -> dict:
    """(W, Theta, c, nu) of one full Euler-angle state near a regular precession.

    (u, upsilon) of the state give the reference precession (W, Theta) (the one nearest W_guess, or the one
    with the smallest nutation energy); c is the `theta` amplitude (h = m omega0^2 c^2 / 2) and nu the phase
    in theta = Theta + c cos(nu), Omega_x = -c omega0 sin(nu), both to leading order in c.
    """
    lam, alpha, mu = params["lam"], params["alpha"], params["mu"]
    _vx, _vy, om_x, om_y, om_z, theta = (float(v) for v in x[:6])
    u = lam * om_z
    ups = om_y * np.sin(theta) + lam * om_z * np.cos(theta)
    options = precession_from_momenta(u, ups)
    if not options:
        raise AnalysisError("no regular precession has the momenta of this state")
    if W_guess is not None:
        W, Theta = min(options, key=lambda wt: abs(wt[0] - W_guess))
    else:
        W, Theta = min(options, key=lambda wt: nutation_energy(theta, om_x, u, ups, wt[0], wt[1], lam, alpha, mu))
    h = max(nutation_energy(theta, om_x, u, ups, W, Theta, lam, alpha, mu), 0.0)
    w2, V2, _m = (float(v) for v in _precession_fn()(W, Theta, [lam, alpha, mu, params.get("rho", 0.0)]))
    omega0 = np.sqrt(w2)
    return {
        "W": W,
        "theta": Theta,
        "c": float(np.sqrt(2 * h / V2)),
        "nu": float(np.arctan2(-om_x / omega0, theta - Theta)),
        "h": h,
        "omega0": float(omega0),
    }
