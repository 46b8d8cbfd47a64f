"""Integration of the full equations of motion with CasADi's CVODES, returning trajectories and invariants.

The model supplies CasADi expressions; this module only turns them into an integrator, runs it on a
time grid, and checks that the motion stayed where the equations hold (contact kept, N > 0; away from
the Euler-angle singularity sin(theta) = 0).  A run that leaves that domain stops there and says why.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tippe_bif.model.equations import N_STATE, STATE_NAMES, full_model, symbols
from tippe_bif.model.friction import DEFAULT_SLIP_REGULARISATION
from tippe_bif.model.parameters import TopParameters


@dataclass
class Trajectory:
    t: np.ndarray
    x: np.ndarray                 # (len(t), 8) states, columns STATE_NAMES
    energy: np.ndarray
    u: np.ndarray
    upsilon: np.ndarray
    jellett: np.ndarray
    normal: np.ndarray
    stop_reason: str = "reached end"
    params: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        return self.x[:, STATE_NAMES.index(name)]


_INTEGRATORS: dict = {}


def _integrator(model: str, rtol: float, atol: float, max_steps: int):
    key = (model, rtol, atol, max_steps)
    if key not in _INTEGRATORS:
        fm = full_model(model)
        x, p, delta = symbols()
        pp = ca.vertcat(p, delta)
        dae = {"x": x, "p": pp, "ode": fm.rhs(x, p, delta)}
        opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_steps}
        step = ca.integrator("step", "cvodes", dae, 0.0, 1.0, opts)  # rescaled per call by the grid below
        _INTEGRATORS[key] = (step, dae, opts)
    return _INTEGRATORS[key]


def simulate(
    model: str,
    x0,
    params: TopParameters,
    t_grid,
    *,
    delta: float = DEFAULT_SLIP_REGULARISATION,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    max_steps: int = 200000,
    chunk: int = 50,
) -> Trajectory:
    """Integrate the full Euler-angle equations from x0 over t_grid (increasing, t_grid[0] = start time).

    The grid is integrated in chunks of `chunk` output times; after each chunk the normal force and
    sin(theta) are checked, and the run stops at the last good chunk with a recorded reason if contact
    is lost (N <= 0) or the Euler angles become singular (|sin theta| < 1e-6).
    """
    t_grid = np.asarray(t_grid, dtype=float)
    x0 = np.asarray(x0, dtype=float).reshape(N_STATE)
    fm = full_model(model)
    _, dae, opts = _integrator(model, rtol, atol, max_steps)
    pvec = np.array(params.vector() + [delta])
    xs = [x0]
    reason = "reached end"
    i = 0
    while i < len(t_grid) - 1:
        j = min(i + chunk, len(t_grid) - 1)
        sub = t_grid[i : j + 1]
        integ = ca.integrator("sim", "cvodes", dae, float(sub[0]), list(sub[1:]), opts)
        try:
            out = np.array(integ(x0=xs[-1], p=pvec)["xf"]).T
        except RuntimeError as exc:
            reason = f"integrator failed: {str(exc).splitlines()[0][:120]}"
            break
        ok = np.all(np.isfinite(out), axis=1)
        ok &= np.abs(np.sin(out[:, 5])) > 1e-6
        normal = np.array([float(fm.normal(row, params.vector(), delta)) for row in out])
        ok &= normal > 0
        if not ok.all():
            bad = int(np.argmin(ok))
            xs.extend(out[:bad])
            reason = "left the domain: contact lost (N <= 0)" if normal[bad] <= 0 else "left the domain: sin(theta) = 0"
            break
        xs.extend(out)
        i = j
    x = np.array(xs)
    t = t_grid[: len(x)]
    inv = fm.invariants.map(len(x))(x.T, params.vector())
    normal = np.array(fm.normal.map(len(x))(x.T, params.vector(), delta)).ravel()
    energy, u, upsilon, jel = (np.array(v).ravel() for v in inv)
    return Trajectory(t, x, energy, u, upsilon, jel, normal, reason, params.as_dict() | {"model": model})
