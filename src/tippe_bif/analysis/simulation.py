"""Integration of the full equations of motion with CasADi's CVODES, returning trajectories and invariants.

The model supplies CasADi expressions; this module only turns them into an integrator, runs it on a
time grid, and checks that the motion stayed where the equations hold (contact kept, N > 0; away from
the Euler-angle singularity sin(theta) = 0).  A run that leaves that domain stops there and says why.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tippe_bif.analysis.chunks import integrate_in_chunks
from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.analysis.stick_slip import normal_along, simulate_stick_slip, slip_floor
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.equations import N_STATE, STATE_NAMES, full_model, symbols
from tippe_bif.model.friction import DEFAULT_SLIP_REGULARISATION
from tippe_bif.model.parameters import TopParameters, law_argument, takes_top


@dataclass
class Trajectory:
    t: np.ndarray
    x: np.ndarray  # (len(t), 8) states, columns STATE_NAMES
    energy: np.ndarray
    u: np.ndarray
    upsilon: np.ndarray
    jellett: np.ndarray
    normal: np.ndarray
    stop_reason: str = "reached end"
    params: dict = field(default_factory=dict)
    # the stick-slip phase log of an exact dry run (`tippe_bif.analysis.stick_slip.Phase`); empty otherwise
    phases: tuple = ()

    state_names = STATE_NAMES

    def column(self, name: str) -> np.ndarray:
        return self.x[:, self.state_names.index(name)]

    def __repr__(self) -> str:  # a summary, not the arrays
        span = f"t {self.t[0]:.6g}..{self.t[-1]:.6g}" if len(self.t) else "empty"
        law = f"{self.params['model']!r}, " if "model" in self.params else ""
        return f"{type(self).__name__}({law}{len(self.t)} samples, {span}, stop_reason={self.stop_reason!r})"


def check_simulation_inputs(x0, params, t_grid, n_state: int, names, sequence_ok: bool = False):
    """(x0, t_grid) as float arrays, or ValueError in one line naming what is wrong (the entry points' check)."""
    if not isinstance(params, TopParameters) and not (sequence_ok and isinstance(params, (list, tuple, np.ndarray))):
        raise AnalysisError(
            f"params must be a TopParameters (e.g. tippe_bif.TopParameters(lam=1.1)); got {type(params).__name__}",
            "params",
        )
    try:
        x = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise AnalysisError(f"x0 must be {n_state} numbers ({', '.join(names)}); got {x0!r}", "x0") from None
    if x.size != n_state or not np.all(np.isfinite(x)):
        raise AnalysisError(f"x0 must be {n_state} finite numbers ({', '.join(names)}); got shape {x.shape}", "x0")
    try:
        t = np.asarray(t_grid, dtype=float)
    except (TypeError, ValueError):
        raise AnalysisError(f"t_grid must be a 1-d increasing array of times; got {t_grid!r}", "t_grid") from None
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        shape = f"shape {t.shape}" if t.ndim != 1 or t.size < 2 else "values not finite and strictly increasing"
        raise AnalysisError(
            f"t_grid must be a 1-d strictly increasing array of at least 2 finite times; got {shape}", "t_grid"
        )
    return x.reshape(n_state), t


class NewtonEulerTrajectory(Trajectory):
    """A Trajectory of the Newton-Euler (quaternion) formulation: x has the 11 columns of its STATE_NAMES."""

    from tippe_bif.model.newton_euler import STATE_NAMES as state_names

    @property
    def e_zeta(self) -> np.ndarray:
        """(len(t), 3) symmetry axis in space."""
        from tippe_bif.model.newton_euler import QUATERNION, rotation_matrices

        return rotation_matrices(self.x[:, QUATERNION])[:, :, 2]

    @property
    def theta(self) -> np.ndarray:
        """Nutation angle, well defined everywhere (including through the upright and inverted states)."""
        ez = self.e_zeta
        return np.arctan2(np.hypot(ez[:, 0], ez[:, 1]), ez[:, 2])

    def euler(self) -> np.ndarray:
        """The trajectory as Euler-angle states (see to_euler_angles; singular where sin(theta) = 0)."""
        from tippe_bif.model.newton_euler import to_euler_angles

        return to_euler_angles(self.x)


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


def _along(model_fns, x, pvec, delta) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(E, u, upsilon, L, N) along the states x, by the formulation's mapped Functions."""
    energy, u, upsilon, jellett = (np.array(v).ravel() for v in model_fns.invariants.map(len(x))(x.T, pvec))
    return energy, u, upsilon, jellett, np.array(model_fns.normal.map(len(x))(x.T, pvec, delta)).ravel()


def contact_check(normal_fn, pvec, delta, other_ok, other_reason):
    """A domain check for integrate_in_chunks: contact kept (N > 0), finite, and `other_ok(out)` row-wise."""

    def check(out):
        normal = np.array(normal_fn.map(len(out))(out.T, pvec, delta)).ravel()
        ok = np.all(np.isfinite(out), axis=1) & other_ok(out) & (normal > 0)
        if ok.all():
            return None, ""
        bad = int(np.argmin(ok))
        return bad, "left the domain: contact lost (N <= 0)" if normal[bad] <= 0 else other_reason

    return check


@takes_top
def _top_of(*, lam, alpha, mu, rho, eps) -> TopParameters:
    """The simulated top from ``top=`` or the keywords: `takes_top`'s defaults and conflict checks."""
    return TopParameters(lam, alpha, mu, rho, eps)


def simulate(
    law: str | None = None,
    x0=None,
    top: TopParameters | None = None,
    t_grid=None,
    *,
    delta: float = DEFAULT_SLIP_REGULARISATION,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    max_steps: int = 200000,
    chunk: int = 50,
    params: TopParameters | None = None,
    model: str | None = None,
    **top_keywords: float,
) -> Trajectory:
    """Integrate the full Euler-angle equations from x0 over t_grid (increasing, t_grid[0] = start time).

    The top: ``top`` (a TopParameters, also the third positional argument, as before) or the keywords lam, alpha,
    mu, rho, eps with TopParameters' defaults, as in every physics function (a keyword that disagrees with
    ``top`` is an error).  ``params=`` is the deprecated name of ``top``, ``model=`` that of ``law``.

    State x (8 numbers, dimensionless; `tippe_bif.model.equations.STATE_NAMES`):
      V_GX, V_GY        horizontal velocity of the centre of mass in the space frame, in units of R/T
      Omega_x, Omega_y, Omega_z   angular velocity in the semifixed frame Gxyz (x along the line of nodes,
                        z along the symmetry axis), in units of 1/T
      theta, psi, phi   Euler angles (nutation, precession, proper rotation), rad
    with T = sqrt(A/(m g a)) the time unit (t_grid is in units of T; `PhysicalTop.time_unit` converts).
    Build states with `regular_precession_state(W, theta, lam, ...)` (a regular precession, optionally with a
    nutation velocity omega_x) or `launch_state(spin, tilt)` (spin about the symmetry axis, tilted, centre of
    mass at rest).  The Euler angles are singular at theta = 0 and pi: for launches from (near) vertical spin
    use `simulate_newton_euler` (quaternions) with `tippe_bif.analysis.inversion.initial_state`.

    The grid is integrated in chunks of `chunk` output times; after each chunk the normal force and
    sin(theta) are checked, and the run stops at the last good chunk with a recorded reason if contact
    is lost (N <= 0) or the Euler angles become singular (|sin theta| < 1e-6).
    """
    law = law_argument("simulate", law, model)
    if law is None or x0 is None:
        raise TypeError(f"simulate() missing the {'friction law `law`' if law is None else 'initial state `x0`'}")
    if params is not None:
        warnings.warn("simulate(params=...) is deprecated: the top is `top`", DeprecationWarning, stacklevel=2)
        if top is not None:
            raise TypeError("simulate() got the top twice (give it once, as `top`)")
        top = params
    unknown = sorted(set(top_keywords) - set(TopParameters.__dataclass_fields__))
    if unknown:
        raise TypeError(f"simulate() got an unexpected keyword argument {unknown[0]!r}")
    if top is None and "lam" not in top_keywords:
        raise AnalysisError(
            "simulate needs the top: top=TopParameters(...) or the keywords lam (alpha, mu, ...)", "top"
        )
    top = _top_of(top=top, **top_keywords)
    return _simulate(law, x0, top, t_grid, delta=delta, rtol=rtol, atol=atol, max_steps=max_steps, chunk=chunk)


@honour_interrupts()
def _simulate(
    model: str, x0, params: TopParameters, t_grid, *, delta: float, rtol: float, atol: float, max_steps: int, chunk: int
) -> Trajectory:
    x0, t_grid = check_simulation_inputs(x0, params, t_grid, N_STATE, STATE_NAMES)
    fm = full_model(model)
    _, dae, opts = _integrator(model, rtol, atol, max_steps)
    pvec = np.array(params.vector() + [delta])

    check = contact_check(
        fm.normal,
        params.vector(),
        delta,
        lambda out: np.abs(np.sin(out[:, 5])) > 1e-6,
        "left the domain: sin(theta) = 0",
    )

    x, reason = integrate_in_chunks(dae, opts, x0, pvec, t_grid, chunk, check)
    energy, u, upsilon, jellett, normal = _along(fm, x, params.vector(), delta)
    return Trajectory(
        t_grid[: len(x)], x, energy, u, upsilon, jellett, normal, reason, params.as_dict() | {"model": model}
    )


@honour_interrupts()
def simulate_newton_euler(
    model,
    x0_ne,
    params,
    t_grid,
    *,
    delta: float | None = None,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    max_steps: int = 200000,
    chunk: int = 50,
):
    """Integrate the Newton-Euler (quaternion) equations with CVODES from x0_ne over t_grid.

    params: a TopParameters or a sequence (lam, alpha, mu, rho, eps).  The quaternion is renormalised at the
    start and at every chunk boundary; the run stops at the last good output with a recorded reason if
    contact is lost (N <= 0), the state stops being finite or the integrator fails.  There is no attitude
    singularity to stop at, so this is the simulator for tops that pass near the vertical.

    delta: the slip regularisation.  None (the default) means exact: for the dry law the event-driven stick-slip
    integration of `tippe_bif.analysis.stick_slip` (Coulomb's law with a true stick phase; the phase log is in
    `phases`), for the other laws the default DEFAULT_SLIP_REGULARISATION where they use one (the Contensou laws'
    |v| and |omega|; viscous friction ignores it).  A number: the dry law regularised at that delta.
    params["delta"] of the result records which ran (None: exact).
    """
    from tippe_bif.model import newton_euler as ne

    x0, t_grid = check_simulation_inputs(x0_ne, params, t_grid, ne.N_STATE, ne.STATE_NAMES, sequence_ok=True)
    nem = ne.newton_euler_model(model)
    pvec, pdict = ne.param_vector(params)
    if delta is None and nem.law.name == "dry":
        xarr, reason, phases = simulate_stick_slip(
            x0_ne, params, t_grid, rtol=rtol, atol=atol, max_steps=max_steps, chunk=chunk
        )
        energy, u, upsilon, jellett, _ = _along(nem, xarr, pvec, DEFAULT_SLIP_REGULARISATION)
        normal = normal_along(xarr, pvec, t_grid[: len(xarr)], phases, slip_floor(atol, rtol))
        info = pdict | {"model": "dry", "delta": None}
        return NewtonEulerTrajectory(
            t_grid[: len(xarr)], xarr, energy, u, upsilon, jellett, normal, reason, info, phases
        )
    delta = DEFAULT_SLIP_REGULARISATION if delta is None else float(delta)
    x, p, d = ne.symbols()
    dae = {"x": x, "p": ca.vertcat(p, d), "ode": nem.rhs(x, p, d)}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_steps}

    def normalised(state):
        state = np.array(state, dtype=float)
        state[ne.QUATERNION] /= np.linalg.norm(state[ne.QUATERNION])
        return state

    check = contact_check(nem.normal, pvec, delta, lambda out: np.all(np.isfinite(out), axis=1), "state not finite")

    xarr, reason = integrate_in_chunks(dae, opts, x0, np.array(pvec + [delta]), t_grid, chunk, check, normalised)
    energy, u, upsilon, jellett, normal = _along(nem, xarr, pvec, delta)
    return NewtonEulerTrajectory(
        t_grid[: len(xarr)],
        xarr,
        energy,
        u,
        upsilon,
        jellett,
        normal,
        reason,
        pdict | {"model": nem.law.name, "delta": delta if nem.law.name != "viscous" else None},
    )
