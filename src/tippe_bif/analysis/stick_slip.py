"""Dry (Coulomb) friction done exactly: the full motion as slip and stick phases with located switching events.

Coulomb's law is set-valued at zero slip: a sliding contact feels f = -v_P/|v_P| (traction per unit eps N), a
contact at rest any force inside the cone |f| <= 1.  The standard event-driven treatment (Leine & Glocker; Pfeiffer
& Glocker; Siconos) integrates two smooth vector fields and switches between them at located events:

* slip: the Newton-Euler equations with f = -v_P/|v_P| exactly (`tippe_bif.model.friction.COULOMB_SLIP`, no
  regularisation).  The field is singular at v_P = 0, which the slip reaches in FINITE time: near the end |v_P|
  falls linearly, d|v_P|/dt = -r with r > 0 of order eps K (the Coulomb deceleration), so the slip cannot be
  integrated into its zero.  The event is located on |v_P| = floor (floor = max(SLIP_FLOOR, SLIP_FLOOR_PER_ATOL
  max(atol, rtol)), far below any physical slip but well above what the integrator resolves) and the rest of the
  approach is taken analytically: the slip dies floor/r later, the state is advanced by that time along the field
  (first order; the neglected term is O(floor^2)) and put exactly on the no-slip set (V_G adjusted).  Only the part
  |v_P| >= floor of the slip field ever enters a result; below the floor the law is saturated so that an integrator
  that stepped past the event stays finite until the event is located.
* stick: the rolling motion, contact point at rest, friction = the constraint force (`rolling_expressions` of
  `tippe_bif.model.newton_euler`, solved exactly from the Newton-Euler equations with d v_P/dt = 0).  It conserves
  energy and Jellett's L; V_G stays on the constraint (a numerical drift is pulled back by a Baumgarte term).

Switching.  slip -> stick when the slip reaches zero and the rolling motion's traction is inside the cone
(chi = |f_req| <= 1); if it is outside, the slip passes through zero and goes on (restarted as below).  stick ->
slip when chi reaches 1 (event on 1 - chi, a smooth function of the state), the slip starting in the direction
opposite the constraint force, so that the friction is continuous (f = f_req at the switch): a slip of
SLIP_RESTART_FLOORS floors is put along -f_req/|f_req|.  Events are located by bracketing on the output grid and
then Brent's method on the end time of one CVODES integration from the last output (to ~1e-13 in time), so they are
as accurate as the integrator.

`simulate_stick_slip` returns the states on the grid, the stop reason and the phase log (`Phase`: start, end,
"slip" or "stick", why it ended).  `tippe_bif.analysis.simulation.simulate_newton_euler` calls it for the dry law
when no delta is given.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from tippe_bif.analysis.chunks import integrate_in_chunks
from tippe_bif.model import newton_euler as ne
from tippe_bif.model.friction import COULOMB_SLIP

SLIP_FLOOR = 1e-10  # smallest slip speed at which the slip phase is ended (velocity units R/T)
SLIP_FLOOR_PER_ATOL = 100.0  # the floor is at least this many absolute tolerances
SLIP_RESTART_FLOORS = 10.0  # a slip restarted from rest starts at this many floors
EVENT_TIME_TOL = 1e-13
PHASE_KINDS = ("slip", "stick")


@dataclass(frozen=True)
class Phase:
    """One phase of a stick-slip run: [start, end] in time units, "slip" or "stick", and why it ended."""

    start: float
    end: float
    kind: str
    reason: str

    def __repr__(self) -> str:
        return f"Phase({self.kind} {self.start:.6g}..{self.end:.6g}: {self.reason})"

    def as_row(self) -> dict[str, object]:
        return {"start": self.start, "end": self.end, "kind": self.kind, "reason": self.reason}


@dataclass(frozen=True)
class _Fns:
    slip_dae: dict
    stick_dae: dict
    slip_loc: dict  # the same fields with the end time h as a parameter (integrated over s in [0, 1])
    stick_loc: dict
    slip: ca.Function  # (x, p) -> v_P (2)
    slip_rate: ca.Function  # (x, p, floor) -> d v_P/dt in the slip phase
    slip_rhs: ca.Function
    normal_slip: ca.Function
    normal_stick: ca.Function
    traction: ca.Function  # (x, p) -> f_req (2)


@lru_cache(maxsize=1)
def _functions() -> _Fns:
    x, p, floor = ne.symbols()
    h = ca.SX.sym("h")
    nem = ne.newton_euler_model(COULOMB_SLIP)
    rhs_slip = nem.rhs(x, p, floor)
    rhs_stick, n_stick, f_req = ne.rolling_expressions(x, p)
    v = ne.slip_expression(x, p)
    pp = ca.vertcat(p, floor)
    return _Fns(
        slip_dae={"x": x, "p": pp, "ode": rhs_slip},
        stick_dae={"x": x, "p": p, "ode": rhs_stick},
        slip_loc={"x": x, "p": ca.vertcat(pp, h), "ode": h * rhs_slip},
        stick_loc={"x": x, "p": ca.vertcat(p, h), "ode": h * rhs_stick},
        slip=ca.Function("slip", [x, p], [v]),
        slip_rate=ca.Function("slip_rate", [x, p, floor], [ca.jtimes(v, x, rhs_slip)]),
        slip_rhs=ca.Function("slip_rhs", [x, p, floor], [rhs_slip]),
        normal_slip=nem.normal,
        normal_stick=ca.Function("normal_stick", [x, p], [n_stick]),
        traction=ca.Function("f_req", [x, p], [f_req]),
    )


def slip_floor(atol: float, rtol: float) -> float:
    """The slip speed at which a slip phase is ended (see the module docstring).

    Above the integrator's resolution of a velocity of order 1 (the slip is a difference of velocities of the size
    of the spin): a stick phase keeps v_P = 0 only to ~rtol, and a state handed on from such a phase must read as
    stuck."""
    return max(SLIP_FLOOR, SLIP_FLOOR_PER_ATOL * max(float(atol), float(rtol)))


def required_traction(x, params) -> np.ndarray:
    """f_req at one Newton-Euler state: the traction per unit eps N that rolling needs there."""
    pvec, _ = ne.param_vector(params)
    return np.array(_functions().traction(np.asarray(x, dtype=float), pvec)).ravel()


def _on_constraint(x, pvec) -> np.ndarray:
    """x with V_G changed so that the contact point is at rest (v_P is V_G plus a term free of V_G)."""
    x = np.array(x, dtype=float)
    x[2:4] -= np.array(_functions().slip(x, pvec)).ravel()
    return x


def _normalised(state):
    state = np.array(state, dtype=float)
    state[ne.QUATERNION] /= np.linalg.norm(state[ne.QUATERNION])
    return state


class _Phases:
    """The state machine: which field runs, its event function, and what happens at its event."""

    def __init__(self, pvec, floor, opts):
        self.f = _functions()
        self.pvec = list(pvec)
        self.floor = floor
        self.opts = opts
        self._loc: dict[str, ca.Function] = {}

    # ----- the two fields
    def dae(self, kind):
        return self.f.slip_dae if kind == "slip" else self.f.stick_dae

    def options(self, kind):
        # the rolling field is smooth and not stiff: Adams keeps E and L to ~1e-10 per 1e3 time units at rtol 1e-13,
        # ten times better than BDF at the same cost; the slip field turns stiff below the floor, where BDF is safe
        return self.opts | {"linear_multistep_method": "adams"} if kind == "stick" else self.opts

    def params(self, kind):
        return np.array(self.pvec + [self.floor]) if kind == "slip" else np.array(self.pvec)

    def normal(self, kind, xs):
        n = len(xs)
        if kind == "slip":
            return np.array(self.f.normal_slip.map(n)(xs.T, self.pvec, self.floor)).ravel()
        return np.array(self.f.normal_stick.map(n)(xs.T, self.pvec)).ravel()

    def event(self, kind, xs) -> np.ndarray:
        """Event function along states (rows): positive inside the phase, 0 at its event."""
        xs = np.atleast_2d(xs)
        n = len(xs)
        if kind == "slip":
            v = np.array(self.f.slip.map(n)(xs.T, self.pvec))
            return np.hypot(v[0], v[1]) - self.floor
        f = np.array(self.f.traction.map(n)(xs.T, self.pvec))
        return 1.0 - np.hypot(f[0], f[1])

    def check(self, kind):
        def check(out):
            with np.errstate(all="ignore"):
                normal = self.normal(kind, out)
                g = self.event(kind, out)
            finite = np.all(np.isfinite(out), axis=1) & np.isfinite(normal)
            bad = np.flatnonzero(~finite | (normal <= 0) | ~(g > 0))
            if not bad.size:
                return None, ""
            i = int(bad[0])
            if not finite[i]:
                return i, "state not finite"
            if normal[i] <= 0:
                return i, "left the domain: contact lost (N <= 0)"
            return i, "event"

        return check

    # ----- events
    def advance(self, kind, x, h) -> np.ndarray:
        """The state a time h >= 0 after x along the field of `kind` (one CVODES run over s in [0, 1])."""
        if h <= 0:
            return np.array(x, dtype=float)
        if kind not in self._loc:
            dae = self.f.slip_loc if kind == "slip" else self.f.stick_loc
            self._loc[kind] = ca.integrator(f"locate_{kind}", "cvodes", dae, 0.0, 1.0, self.options(kind))
        pp = np.concatenate([self.params(kind), [h]])
        return np.array(self._loc[kind](x0=x, p=pp)["xf"]).ravel()

    def locate(self, kind, x_a, t_a, t_b) -> tuple[float, np.ndarray]:
        """(t_e, x_e): the event of the phase `kind` between t_a (event function > 0 at x_a) and t_b (<= 0)."""
        if not float(self.event(kind, x_a)[0]) > 0:  # the phase started on its own event (a grazing switch)
            return t_a, np.array(x_a, dtype=float)
        if kind == "slip":
            return self._locate_slip_end(x_a, t_a, t_b)
        return self._bracketed(kind, x_a, t_a, t_b - t_a)

    def _bracketed(self, kind, x_a, t_a, span) -> tuple[float, np.ndarray]:
        """Brent's method on the end time h in [0, span] of one integration from x_a (event inside the bracket)."""

        def g(h):
            return float(self.event(kind, self.advance(kind, x_a, h))[0])

        if not g(span) <= 0:  # the integration from x_a lands a hair inside the phase: the event is at the end
            return t_a + span, self.advance(kind, x_a, span)
        h = brentq(g, 0.0, span, xtol=EVENT_TIME_TOL, rtol=4 * np.finfo(float).eps)
        return t_a + h, self.advance(kind, x_a, h)

    def _approach_rate(self, x) -> float:
        """r = -d|v_P|/dt in the slip phase (> 0 while the slip shrinks)."""
        v = np.array(self.f.slip(x, self.pvec)).ravel()
        rate = np.array(self.f.slip_rate(x, self.pvec, self.floor)).ravel()
        return -float(v @ rate) / float(np.hypot(*v))

    def _locate_slip_end(self, x_a, t_a, t_b) -> tuple[float, np.ndarray]:
        # Newton steps on |v_P| = floor from the slipping side, each to where the present approach rate would take
        # the slip to the floor: near the end |v_P| is nearly linear in t, so a step overshoots by O(step^2) at most
        # and the bracket handed to Brent's method reaches only a hair into the saturated field below the floor
        # (where a long integration is stiff and slow).
        x, t = np.array(x_a, dtype=float), t_a
        for _ in range(60):
            g = float(self.event("slip", x)[0])
            r = self._approach_rate(x)
            left = t_b - t
            step = min(1.02 * g / r, left) if r > 0 else left
            if step <= EVENT_TIME_TOL:
                return t, x
            x_new = self.advance("slip", x, step)
            if not float(self.event("slip", x_new)[0]) > 0:
                return self._bracketed("slip", x, t, step)
            x, t = x_new, t + step
        return self._bracketed("slip", x, t, t_b - t)

    def start_slip(self, x, why) -> tuple[str, np.ndarray, str]:
        """A slip restarted from rest: along -f_req/|f_req|, so that the friction starts as the constraint force."""
        x = _on_constraint(x, self.pvec)
        f = np.array(self.f.traction(x, self.pvec)).ravel()
        direction = -f / np.linalg.norm(f)
        x[2:4] += SLIP_RESTART_FLOORS * self.floor * direction
        return "slip", x, why

    def initial(self, x) -> str:
        """The phase a state starts in: slip if it slips, else stick (inside the cone) or slip (outside)."""
        speed = float(self.event("slip", x)[0]) + self.floor
        if speed > self.floor:
            return "slip"
        chi = float(1.0 - self.event("stick", _on_constraint(x, self.pvec))[0])
        return "stick" if chi <= 1 else "slip"

    def switch(self, kind, t_e, x_e) -> tuple[float, str, np.ndarray, str]:
        """After the event of `kind` at (t_e, x_e): (start time, next kind, its start state, why `kind` ended)."""
        if kind == "stick":
            nxt, x, why = self.start_slip(x_e, "friction cone reached (|f_req| = 1): slips")
            return t_e, nxt, x, why
        # the slip reaches the floor; its remaining approach to 0 is linear: d|v|/dt = -r
        speed = float(self.event("slip", x_e)[0]) + self.floor
        r = self._approach_rate(x_e)
        dt = speed / r if r > 0 else 0.0
        x_0 = x_e + dt * np.array(self.f.slip_rhs(x_e, self.pvec, self.floor)).ravel()
        x_0 = _on_constraint(x_0, self.pvec)
        chi = float(1.0 - self.event("stick", x_0)[0])
        if chi <= 1:
            return t_e + dt, "stick", x_0, f"slip reached 0 with |f_req| = {chi:.4g} <= 1: sticks"
        nxt, x, why = self.start_slip(x_0, f"slip reached 0 with |f_req| = {chi:.4g} > 1: slips on")
        return t_e + dt, nxt, x, why


def simulate_stick_slip(
    x0, params, t_grid, *, rtol=1e-11, atol=1e-12, max_steps=200000, chunk=50, max_phases=10000
) -> tuple[np.ndarray, str, tuple[Phase, ...]]:
    """Exact Coulomb stick-slip from the Newton-Euler state x0 over t_grid: (states on the grid, stop reason, phases).

    The states are the grid's, up to the last good one if the run stops early (contact lost, integrator failure,
    more than max_phases phases: Zeno-like chattering is not resolved, it stops the run with that reason).
    """

    pvec, _ = ne.param_vector(params)
    t_grid = np.asarray(t_grid, dtype=float)
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_steps}
    machine = _Phases(pvec, slip_floor(atol, rtol), opts)
    x = _normalised(np.asarray(x0, dtype=float).reshape(ne.N_STATE))
    kind = machine.initial(x)
    if kind == "stick":
        x = _on_constraint(x, pvec)
    elif float(machine.event("slip", x)[0]) <= 0:  # at rest outside the cone
        kind, x, _ = machine.start_slip(x, "")
    states = [x]
    phases: list[Phase] = []
    t, start, k, reason = float(t_grid[0]), float(t_grid[0]), 1, "reached end"
    while k < len(t_grid):
        grid = np.concatenate([[t], t_grid[k:]])
        xs, why = integrate_in_chunks(
            machine.dae(kind),
            machine.options(kind),
            x,
            machine.params(kind),
            grid,
            chunk,
            machine.check(kind),
            _normalised,
        )
        states.extend(xs[1:])
        k += len(xs) - 1
        if why != "event":
            t_last = float(grid[len(xs) - 1])
            phases.append(Phase(start, t_last, kind, "end of run" if why == "reached end" else why))
            reason = why
            break
        t_a = float(grid[len(xs) - 1])
        t_e, x_e = machine.locate(kind, xs[-1], t_a, float(t_grid[k]))
        t_next, nxt, x_next, why_end = machine.switch(kind, t_e, x_e)
        phases.append(Phase(start, t_e if kind == "stick" else t_next, kind, why_end))
        while k < len(t_grid) and t_grid[k] <= t_next:  # a grid time inside the (sub-floor) approach
            states.append(x_next)
            k += 1
        kind, x, t, start = nxt, _normalised(x_next), t_next, t_next
        if len(phases) >= max_phases:
            reason = f"more than {max_phases} stick-slip phases (chattering)"
            phases.append(Phase(start, t, kind, reason))
            break
    else:  # the grid ran out right after an event: the phase that had just begun
        phases.append(Phase(start, max(start, float(t_grid[-1])), kind, "end of run"))
    return np.array(states), reason, tuple(phases)


def join_phases(first, second) -> tuple[Phase, ...]:
    """The phase logs of two consecutive runs (the second starting where the first ended) as one log: a phase cut
    by the end of the first run ("end of run") and continued by the second is merged into one."""
    first, second = tuple(first), tuple(second)
    if first and second and first[-1].reason == "end of run" and first[-1].kind == second[0].kind:
        merged = Phase(first[-1].start, second[0].end, second[0].kind, second[0].reason)
        return first[:-1] + (merged,) + second[1:]
    return first + second


def phase_summary(phases, digits=6) -> str:
    """A phase log as one line: ``slip 0-1.22485; stick 1.22485-1200`` (times to `digits` significant digits)."""
    return "; ".join(f"{p.kind} {p.start:.{digits}g}-{p.end:.{digits}g}" for p in phases)


def normal_along(xs, pvec, t, phases, floor) -> np.ndarray:
    """N along a stick-slip run: the rolling motion's normal force in stick phases, the slip field's in slip."""
    f = _functions()
    xs = np.atleast_2d(np.asarray(xs, dtype=float))
    stick = np.array([phase_at(phases, ti) == "stick" for ti in t], dtype=bool)
    n_slip = np.array(f.normal_slip.map(len(xs))(xs.T, pvec, floor)).ravel()
    n_stick = np.array(f.normal_stick.map(len(xs))(xs.T, pvec)).ravel()
    return np.where(stick, n_stick, n_slip)


def phase_at(phases, t) -> str:
    """The kind of the phase that contains time t (the last one if t is past the end)."""
    for ph in phases:
        if ph.start <= t <= ph.end:
            return ph.kind
    return phases[-1].kind if phases else ""


__all__ = [
    "Phase",
    "PHASE_KINDS",
    "SLIP_FLOOR",
    "simulate_stick_slip",
    "required_traction",
    "slip_floor",
    "phase_at",
    "normal_along",
    "join_phases",
    "phase_summary",
]
