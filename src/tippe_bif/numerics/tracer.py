"""Pseudo-arclength continuation of a solution curve of F(x) = 0, F: R^(n+1) -> R^n.

Algorithm (Keller's pseudo-arclength method in the predictor-corrector form of
Allgower & Georg, "Numerical Continuation Methods", ch. 2-3):

* tangent t = unit kernel vector of J = dF/dx (cofactors, or SVD), oriented so that t.t_prev > 0;
* predictor u + h t, corrector = Newton on [F(u) = 0, t.(u - u_pred) = 0];
* a step is rejected (h halved, retried) when Newton fails for any reason,
  the corrected point has a rank-deficient J, or the tangent turned by more
  than ``max_angle``; accepted steps adapt h to the Newton iteration count;
* two guards against jumping onto another solution curve (near a branch point,
  or a neighbouring component closer than the predictor error): a sudden rise
  of the tangent turning rate rejects the step, and a step that flips the sign
  of det [J; t^T] is accepted only if two half steps reproduce it;
* leaving the box window (or crossing a target value) puts the last point on
  the boundary by a corrector with that coordinate pinned;
* returning to the start point with the same orientation closes the loop
  exactly (the last point is a copy of the first);
* after tracing, sign changes of the test functions (LP: t[parameter_index];
  BP: normalised det [J; t^T]; user functions) between consecutive points are
  located by Illinois iteration and inserted into the point list.

Every branch end gets a stop reason from ``StopReason``. When the step size
falls below the minimum, the reason reflects the cause of the failed attempts
since the last accepted point: any non-finite F/J -> "left the domain (F
undefined)", else any singular system -> "singular Jacobian", else "step below
minimum".

Logging (logger ``tippe_bif.numerics.tracer``, DEBUG): every rejected step with its cause, every change of
the step size, and the end of each traced direction with its stop reason: a trace of the corrector as
BifurcationKit's ``verbosity`` gives (``tippe-bif run -vv``, or ``logging.basicConfig(level=logging.DEBUG)``).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tippe_bif.interrupt import check_interrupt

from . import newton as nw
from .branch import Branch, BranchPoints, SpecialPoint, StopReason
from .errors import NumericsError
from .problem import ContinuationProblem, bordered_det
from .special import TracePoint, find_sign_changes, locate_zero

_EVENT_FAILED = "event_failed"
_START = "start point"

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ContinuationSettings:
    """Step control and tolerances. Lengths are in scaled coordinates u = x / scale."""

    initial_step: float = 0.01
    min_step: float = 1e-8
    max_step: float = 0.1
    max_points: int = 2000  # accepted continuation points per traced direction
    step_grow: float = 1.5
    step_shrink: float = 0.5
    fast_iterations: int = 3  # Newton iterations <= this: grow the step
    slow_iterations: int = 6  # Newton iterations >= this: shrink the step
    newton_max_iter: int = 12
    ftol: float = 1e-12  # max |F| at every returned point
    xtol: float = 1e-10  # last Newton step must be below this
    max_angle: float = 0.3  # radians between consecutive tangents
    rank_tol: float = 1e-12  # relative singular-value threshold for J
    locate_tol: float = 1e-12  # special-point location tolerance on the chord
    locate_max_iter: int = 100
    closure_tol: float = 1e-8  # distance at which a returning branch counts as closed
    jump_angle: float = 0.01  # tangent turns above this are checked by the jump guard
    jump_factor: float = 2.5  # ... and rejected if the turning rate grew more than this

    def __post_init__(self) -> None:
        if not (0 < self.min_step <= self.max_step):
            raise NumericsError("need 0 < min_step <= max_step", "min_step")
        if not (self.initial_step > 0):
            raise NumericsError("initial_step must be positive", "initial_step")
        if self.max_points < 1:
            raise NumericsError("max_points must be >= 1", "max_points")
        if not (0 < self.step_shrink < 1 < self.step_grow):
            raise NumericsError("need 0 < step_shrink < 1 < step_grow", "step_shrink")
        if not (0 < self.max_angle < math.pi / 2):
            raise NumericsError("max_angle must lie in (0, pi/2)", "max_angle")

    def replace(self, **changes) -> ContinuationSettings:
        return dataclasses.replace(self, **changes)


@dataclass
class _Half:
    points: list[TracePoint] = field(default_factory=list)
    reason: str = ""
    note: str = ""
    closed: bool = False


class _Tracer:
    def __init__(
        self, problem: ContinuationProblem, settings: ContinuationSettings, target: tuple[int, float] | None
    ) -> None:
        self.p = problem
        self.s = settings
        self.target = target
        self.cos_max = math.cos(settings.max_angle)

    # -- one predictor-corrector step ---------------------------------------
    def _point_at(self, res: nw.NewtonResult, t_ref: np.ndarray, step: float) -> TracePoint | str:
        u, _F, J = res.solution()
        t, det, g, singular = self.p.oriented_tangent(u, J, t_ref, self.s.rank_tol)
        if singular:
            return nw.SINGULAR
        return TracePoint(u, t, g, res.iterations, step, det)

    def _correct(self, guess, normal, value, max_distance):
        """Bordered Newton from `guess` onto the curve within the plane normal . u = value, with the tracer's
        tolerances, moving at most `max_distance`."""
        return nw.bordered_newton(
            self.p,
            guess,
            normal,
            value,
            ftol=self.s.ftol,
            xtol=self.s.xtol,
            max_iter=self.s.newton_max_iter,
            max_distance=max_distance,
        )

    def _step(self, cur: TracePoint, h: float, prev_rate: float | None) -> TracePoint | str:
        pred = cur.u + h * cur.t
        res = self._correct(pred, cur.t, float(cur.t @ pred), h)
        if not res.ok:
            return res.status
        pt = self._point_at(res, cur.t, h)
        if isinstance(pt, str):
            return pt
        cosang = float(pt.t @ cur.t)
        if cosang < self.cos_max:
            return "angle"
        # Jump guard: near a branch point whose other curve crosses at a small
        # angle the corrector may land on that other curve. That shows up as a
        # sudden jump of the tangent turning rate; halving the step moves the
        # landing hyperplane away from the branch point and removes the jump.
        # A false alarm only costs a smaller step.
        angle = math.acos(min(1.0, cosang))
        if prev_rate is not None and angle > self.s.jump_angle and angle / h > self.s.jump_factor * prev_rate:
            return "tangent jump"
        return pt

    def _confirm(self, cur: TracePoint, new: TracePoint, h: float) -> bool:
        """Re-derive a step that changed the sign of det [J; t^T] via two half steps.

        Such a sign change is either a branch point or a jump onto a neighbouring
        solution curve (two curves closer than the predictor error): in 2-D a jump
        between adjacent components always flips the orientation. The half steps
        have a four times smaller predictor error; landing on the same point of
        the original hyperplane confirms the step."""
        mid = self._step(cur, 0.5 * h, None)
        if isinstance(mid, str):
            return False
        plane = float(cur.t @ (cur.u + h * cur.t))
        dt = float(cur.t @ mid.t)
        pred = mid.u + (plane - float(cur.t @ mid.u)) / dt * mid.t
        res = self._correct(pred, cur.t, plane, h)
        tol = 1e-8 * (1.0 + float(np.max(np.abs(new.u))))
        return res.ok and float(np.linalg.norm(res.u - new.u)) <= tol

    # -- window / target ---------------------------------------------------
    def _crossings(self, a: np.ndarray, b: np.ndarray) -> list[tuple[float, int, float, str]]:
        """(fraction along the chord a->b, coordinate, value, reason) of every
        bound or target crossed by the chord."""
        out: list[tuple[float, int, float, str]] = []
        lo, hi = self.p.lower_u, self.p.upper_u
        for i in range(self.p.dim):
            db = b[i] - a[i]
            if b[i] < lo[i] and db != 0:
                out.append(((lo[i] - a[i]) / db, i, lo[i], StopReason.LEFT_WINDOW))
            if b[i] > hi[i] and db != 0:
                out.append(((hi[i] - a[i]) / db, i, hi[i], StopReason.LEFT_WINDOW))
        if self.target is not None:
            i, v = self.target
            fa, fb = a[i] - v, b[i] - v
            if fa != 0 and (fa * fb < 0 or fb == 0):
                out.append((fa / (fa - fb), i, v, StopReason.REACHED_TARGET))
        out.sort(key=lambda e: (e[0], e[1]))
        return out

    def _event_point(self, cur: TracePoint, new: TracePoint) -> tuple[TracePoint, str] | None:
        """Point of the branch piece cur->new on the first boundary/target crossed."""
        outside = new.u
        reach = float(np.linalg.norm(new.u - cur.u))
        for _ in range(2 * self.p.dim + 2):
            ev = self._crossings(cur.u, outside)
            if not ev:
                return None
            theta, i, value, reason = ev[0]
            theta = min(max(theta, 0.0), 1.0)
            guess = cur.u + theta * (outside - cur.u)
            guess[i] = value
            c = np.zeros(self.p.dim)
            c[i] = 1.0
            res = self._correct(guess, c, value, 2.0 * reach + 1e-12)
            if not res.ok:
                return None
            u = res.solution()[0].copy()
            if u[i] != value:
                # Pin the coordinate exactly and certify F again at the pinned point.
                u[i] = value
                ev2 = self.p.eval_FJ(u)
                if ev2 is None or np.max(np.abs(ev2[0])) > self.s.ftol:
                    return None
                res = nw.NewtonResult(nw.CONVERGED, res.iterations, u, ev2[0], ev2[1])
            if cur.t @ (u - cur.u) < -1e-12 or np.linalg.norm(u - cur.u) > 2.0 * reach + 1e-12:
                return None
            pt = self._point_at(res, cur.t, float(cur.t @ (u - cur.u)))
            if isinstance(pt, str):
                return None
            if self.p.inside(u):
                return pt, reason
            outside = u  # crossed another bound first: retry on the shorter chord
        return None

    # -- loop closure ------------------------------------------------------
    def _try_close(self, cur: TracePoint, start: TracePoint, h: float) -> TracePoint | None:
        D = start.u - cur.u
        dist = float(np.linalg.norm(D))
        sigma = float(cur.t @ D)
        if dist > 1.2 * h or sigma <= 0 or cur.t @ start.t < self.cos_max:
            return None
        pred = cur.u + sigma * cur.t
        res = self._correct(pred, cur.t, float(cur.t @ pred), dist + 1e-12)
        if not res.ok or np.linalg.norm(res.u - start.u) > self.s.closure_tol:
            return None
        return TracePoint(start.u.copy(), start.t.copy(), start.g.copy(), res.iterations, sigma, start.det)

    # -- one direction -----------------------------------------------------
    def trace(self, start: TracePoint, allow_closure: bool) -> _Half:
        s = self.s
        half = _Half(points=[start])
        cur = start
        h = min(max(s.initial_step, s.min_step), s.max_step)
        failures: set[str] = set()
        accepted = 1
        prev_rate: float | None = None
        debug = log.isEnabledFor(logging.DEBUG)  # looked up once: the loop runs thousands of times
        while True:
            check_interrupt()  # CasADi may swallow the KeyboardInterrupt itself: see tippe_bif.interrupt
            if accepted >= s.max_points:
                half.reason = StopReason.MAX_POINTS
                return half
            if allow_closure and accepted >= 3:
                closing = self._try_close(cur, start, h)
                if closing is not None:
                    half.points.append(closing)
                    half.reason = StopReason.CLOSED_LOOP
                    half.closed = True
                    return half
            new = self._step(cur, h, prev_rate)
            if not isinstance(new, str) and (new.det > 0) != (cur.det > 0) and not self._confirm(cur, new, h):
                new = "branch jump"
            if not isinstance(new, str):
                if self._crossings(cur.u, new.u):
                    event = self._event_point(cur, new)
                    if event is None:
                        new = _EVENT_FAILED
                    else:
                        pt, reason = event
                        if np.linalg.norm(pt.u - cur.u) > 1e-13:
                            half.points.append(pt)
                        half.reason = reason
                        return half
            if isinstance(new, str):
                failures.add(new)
                if debug:
                    log.debug(
                        "point %d: step %.3g rejected (%s), retried with %.3g", accepted, h, new, h * s.step_shrink
                    )
                h *= s.step_shrink
                if h < s.min_step:
                    half.reason, half.note = self._failure_reason(failures)
                    if half.reason == StopReason.STEP_BELOW_MIN:
                        r = self._undefined_nearby(cur)
                        if r is not None:
                            half.reason = StopReason.LEFT_DOMAIN
                            half.note = f"F undefined within {r:.1e} of the end point ({half.note.strip('()')})"
                    return half
                continue
            failures.clear()
            prev_rate = math.acos(min(1.0, float(new.t @ cur.t))) / h
            half.points.append(new)
            accepted += 1
            cur = new
            h_was = h
            if new.iterations <= s.fast_iterations:
                h = min(h * s.step_grow, s.max_step)
            elif new.iterations >= s.slow_iterations:
                h = max(h * s.step_shrink, s.min_step)
            if debug and h != h_was:
                log.debug("point %d: %d Newton iterations, step %.3g -> %.3g", accepted, new.iterations, h_was, h)

    def _undefined_nearby(self, cur: TracePoint) -> float | None:
        """Smallest probe radius at which F is undefined next to ``cur``, if any.

        Near a domain edge where F stays finite on the curve (e.g. sqrt(1 - x^2)
        at x -> 1) the corrector fails by roundoff rather than by NaN; probing
        tells that case apart from a genuine step-size breakdown."""
        dirs = [cur.t, -cur.t]
        for i in range(self.p.dim):
            e = np.zeros(self.p.dim)
            e[i] = 1.0
            dirs += [e, -e]
        for k in range(4):
            r = self.s.min_step * 10.0**k
            for v in dirs:
                if self.p.eval_FJ(cur.u + r * v) is None:
                    return r
        return None

    @staticmethod
    def _failure_reason(failures: set[str]) -> tuple[str, str]:
        causes = ", ".join(sorted(failures))
        if _EVENT_FAILED in failures:
            return StopReason.LEFT_WINDOW, f"boundary intersection not resolved; EP at last inside point ({causes})"
        if nw.DOMAIN in failures:
            return StopReason.LEFT_DOMAIN, f"EP at last good point ({causes})"
        if nw.SINGULAR in failures:
            return StopReason.SINGULAR, f"({causes})"
        if nw.STAGNATED in failures:
            causes += "; |F| could not be brought below ftol at this floating-point resolution"
        return StopReason.STEP_BELOW_MIN, f"({causes})"


def _as_problem(problem) -> ContinuationProblem:
    if isinstance(problem, ContinuationProblem):
        return problem
    if isinstance(problem, ca.Function):
        return ContinuationProblem(problem)
    raise TypeError("problem must be a ContinuationProblem or a casadi.Function")


def _start_point(
    p: ContinuationProblem, s: ContinuationSettings, x0, direction, hold: int | None = None
) -> tuple[TracePoint, bool]:
    u0 = p.to_internal(x0)
    if u0.shape != (p.dim,) or not np.all(np.isfinite(u0)):
        raise NumericsError(f"start point must hold {p.dim} finite numbers", "start")
    ev = p.eval_FJ(u0)
    if ev is None:
        raise NumericsError("F is undefined (non-finite or outside the domain) at the start point", "start")
    iterations = 0
    if np.max(np.abs(ev[0])) > s.ftol:
        if hold is None:
            res = nw.min_norm_newton(p, u0, ftol=s.ftol, xtol=s.xtol, max_iter=4 * s.newton_max_iter)
        else:
            pin = np.zeros(p.dim)
            pin[hold] = 1.0
            res = nw.bordered_newton(
                p, u0, pin, float(u0[hold]), ftol=s.ftol, xtol=s.xtol, max_iter=4 * s.newton_max_iter
            )
            if res.ok and res.u is not None:  # keep the held coordinate exactly (re-certified below)
                u_held = res.u.copy()
                u_held[hold] = u0[hold]
                ev_held = p.eval_FJ(u_held)
                if ev_held is not None and np.max(np.abs(ev_held[0])) <= s.ftol:
                    res = nw.NewtonResult(nw.CONVERGED, res.iterations, u_held, ev_held[0], ev_held[1])
        if not res.ok:
            hint = (
                (" (|F| cannot reach ftol there at this floating-point resolution; raise ftol or rescale F)")
                if res.status == nw.STAGNATED
                else ""
            )
            raise NumericsError(f"could not correct the start point onto F = 0 ({res.status}){hint}", "start")
        u0, F0, J0 = res.solution()
        ev, iterations = (F0, J0), res.iterations
    if not p.inside(u0):
        raise NumericsError("start point lies outside the window (bounds)", "start")
    J = ev[1]
    t, singular = nw.null_vector(J, s.rank_tol)
    if np.ndim(direction) == 0:
        sign = 1.0 if float(direction) >= 0 else -1.0
        ip = p.parameter_index
        if ip is not None and abs(t[ip]) > 1e-8:
            ref = t[ip]
        else:
            # Allgower-Georg's induced orientation: det [J; t^T] > 0.
            ref = bordered_det(J, t)
        if ref < 0:
            t = -t
        t = sign * t
    else:
        # A displacement dx in x is dx / scale in u.
        dvec = np.asarray(direction, dtype=float).reshape(-1) / p.scale
        if t @ dvec < 0:
            t = -t
    return TracePoint(u0, t, p.test_values(u0, J, t), iterations, 0.0, bordered_det(J, t)), singular


def _flip(pt: TracePoint, oriented: np.ndarray) -> TracePoint:
    g = pt.g.copy()
    g[oriented] = -g[oriented]
    return TracePoint(pt.u, -pt.t, g, pt.iterations, pt.step, -pt.det)


def _assemble(
    p: ContinuationProblem, s: ContinuationSettings, pts: list[TracePoint], ends: list[tuple[str, str]], closed: bool
) -> Branch:
    """Locate and insert special points, convert to original coordinates."""
    L = len(p.labels)
    inserts: dict[int, list[tuple[float, TracePoint, list[tuple[int, float, str]]]]] = {}
    exact: list[tuple[int, int, str]] = []  # (index into pts, label k, note)
    if len(pts) >= 2 and L:
        G = np.array([q.g for q in pts])
        gmax = np.max(np.where(np.isfinite(G), np.abs(G), 0.0), axis=0)
        floors = p.noise_floor_abs + p.noise_floor_rel * gmax
        for k in range(L):
            for kind, i, j in find_sign_changes(G[:, k], floors[k], closed):
                if kind == "exact":
                    exact.append((i, k, "test value exactly zero at a branch point"))
                    continue
                loc = locate_zero(p, s, pts[i], pts[j], k)
                if not loc.converged:
                    # Keep the nearer bracket end rather than invent an uncertified point.
                    end = i if abs(pts[i].g[k]) <= abs(pts[j].g[k]) else j
                    exact.append((end, k, "location did not converge; nearer bracket end reported"))
                    continue
                on_point = [e for e in (i, j) if np.linalg.norm(pts[e].u - loc.point.u) <= 10 * s.locate_tol]
                if on_point:
                    # The zero is a point of the branch already (e.g. where it ends on a bound): label that point
                    # rather than insert a copy of it.
                    exact.append((on_point[0], k, "located"))
                    continue
                hit = (k, float(loc.point.g[k]), "located")
                group = inserts.setdefault(i, [])
                for entry in group:
                    # Coinciding zeros of different tests share one inserted point.
                    if np.linalg.norm(entry[1].u - loc.point.u) <= 10 * s.locate_tol:
                        entry[2].append(hit)
                        break
                else:
                    group.append((loc.sigma, loc.point, [hit]))
    out: list[TracePoint] = []
    index_of: list[int] = []
    specials: list[tuple[int, int, float, str]] = []  # (index, label k, value, note)
    for i, q in enumerate(pts):
        index_of.append(len(out))
        out.append(q)
        for _, lp, hits in sorted(inserts.get(i, []), key=lambda e: e[0]):
            lp.step = float(np.linalg.norm(lp.u - out[-1].u))
            out.append(lp)
            for k, val, note in hits:
                specials.append((len(out) - 1, k, val, note))
    for i, k, note in exact:
        specials.append((index_of[i], k, float(pts[i].g[k]), note))

    u = np.array([q.u for q in out])
    x = p.to_external(u)
    tan = p.tangent_to_external(np.array([q.t for q in out]))
    G = np.array([q.g for q in out]) if L else np.zeros((len(out), 0))
    test_values = {lab: G[:, k].copy() for k, lab in enumerate(p.labels)}
    bp = BranchPoints(
        x=x,
        tangent=tan,
        test_values=test_values,
        newton_iterations=np.array([q.iterations for q in out], dtype=int),
        step_sizes=np.array([q.step for q in out], dtype=float),
    )
    sps = [SpecialPoint(p.labels[k], x[idx].copy(), idx, val, note) for idx, k, val, note in specials]
    m = len(out)
    if not closed:
        notes = [r if not n else f"{r}: {n}" for r, n in ends]
        if m == 1:
            sps.append(SpecialPoint("EP", x[0].copy(), 0, 0.0, "; ".join(dict.fromkeys(notes))))
        else:
            sps.append(SpecialPoint("EP", x[0].copy(), 0, 0.0, notes[0]))
            sps.append(SpecialPoint("EP", x[m - 1].copy(), m - 1, 0.0, notes[1]))

    def order(sp: SpecialPoint) -> tuple[int, int]:
        if sp.label == "EP":
            return (sp.index, 0 if sp.index == 0 else 2)
        return (sp.index, 1)

    sps.sort(key=order)
    reasons: list[str] = [StopReason.CLOSED_LOOP] if closed else [r for r, _ in ends if r != _START]
    return Branch(points=bp, special_points=sps, stop_reasons=reasons, closed=closed)


def _log_end(direction: str, half: _Half) -> None:
    if log.isEnabledFor(logging.DEBUG):
        note = f" {half.note}" if half.note.startswith("(") else f" ({half.note})" if half.note else ""
        log.debug("%s direction: %d points, stopped: %s%s", direction, len(half.points), half.reason, note)


def continue_branch(
    problem: ContinuationProblem | ca.Function,
    x0: Sequence[float],
    settings: ContinuationSettings | None = None,
    *,
    direction: float | Sequence[float] = 1,
    both_directions: bool = False,
    target: tuple[int, float] | None = None,
    hold: int | None = None,
) -> Branch:
    """Trace the solution curve of F = 0 through (a point near) ``x0``.

    direction : +1 / -1, or a vector in x-space the initial tangent should point along.
        With +1 the tangent component ``t[parameter_index]`` is made positive (if it is
        not ~0), otherwise the orientation det [J; t^T] > 0 is used.
    both_directions : also trace from x0 against ``direction`` and join the halves
        into one branch ordered from the backward end to the forward end.
    target : (coordinate index, value); crossing it ends the branch ON that value
        with reason "reached target".
    hold : coordinate index held fixed while x0 is corrected onto F = 0 (a bordered corrector
        instead of the min-norm one), e.g. a parameter: a start point inside the window then
        stays inside it even when it sits on a bound.

    x0 is corrected onto F = 0 (min-norm Newton) if needed; ValueError if that fails,
    if F is undefined there or x0 is outside the window. A start point with a
    rank-deficient Jacobian gives a one-point branch with reason "singular Jacobian".
    """
    p = _as_problem(problem)
    s = settings or ContinuationSettings()
    tgt = None
    if target is not None:
        ti = int(target[0])
        if not 0 <= ti < p.dim:
            raise NumericsError("target index out of range", "target")
        tgt = (ti, float(target[1]) / p.scale[ti])
    if hold is not None and not 0 <= int(hold) < p.dim:
        raise NumericsError("hold index out of range", "hold")
    start, singular = _start_point(p, s, x0, direction, None if hold is None else int(hold))
    if singular:
        n_ends = 2 if both_directions else 1
        ends: list[tuple[str, str]] = [(StopReason.SINGULAR, "rank-deficient Jacobian at the start point")] * 2
        br = _assemble(p, s, [start], ends, closed=False)
        br.stop_reasons = [StopReason.SINGULAR] * n_ends
        return br
    tracer = _Tracer(p, s, tgt)
    fwd = tracer.trace(start, allow_closure=True)
    _log_end("forward", fwd)
    if fwd.closed:
        return _assemble(p, s, fwd.points, [], closed=True)
    if not both_directions:
        ends = [(_START, ""), (fwd.reason, fwd.note)]
        return _assemble(p, s, fwd.points, ends, closed=False)
    bwd = tracer.trace(_flip(start, p.oriented), allow_closure=False)
    _log_end("backward", bwd)
    back = [_flip(q, p.oriented) for q in reversed(bwd.points[1:])]
    # Step sizes describe how a point was reached, so they travel with the point.
    pts = back + fwd.points
    return _assemble(p, s, pts, [(bwd.reason, bwd.note), (fwd.reason, fwd.note)], closed=False)
