"""The averaged slow system integrated in time, with its stops and Filippov's rule at the dry law's jump.

`integrate_averaged` integrates the slow system
    dW/dt = eps F_W(W, Theta),  dTheta/dt = eps F_Theta(W, Theta),  d ln a/dt = eps g_a(W, Theta)
(the rates of `model.averaged`, a = the chosen amplitude measure) with CVODES, built from the CasADi
expressions of the averaged field, and stops with a recorded reason where the first-order theory stops
holding (sin Theta -> 0, W -> 0, rates not finite).  Dry friction has a discontinuous slow field across the
rolling curve U = 0 (factor U/|U|); crossings are located by bisection and classified with Filippov's rule:
if both sides push towards U = 0 the motion slides on it, and because the dry law conserves Jellett's L
(both one-sided fields are tangent to the same level curve of L) the only sliding vector tangent to U = 0 is
zero, i.e. the top comes to rest at a rolling precession.  (W, Theta) are then held there; the amplitude
rate is left undefined (NaN) because at |U| <~ c the slip changes sign during a nutation period and the
expansion behind g_a does not exist.  If the far side pushes on, the motion crosses and continues.

`tippe_bif.analysis.validation` compares these solutions with the full motion.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from tippe_bif.analysis.chunks import integrator_failure
from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.defaults import SEED_TOP
from tippe_bif.interrupt import check_interrupt
from tippe_bif.model.averaged import averaged_field, check_amplitude, theta_amplitude_squared
from tippe_bif.model.evolutionary import effective_potential, precession_quantities, top_symbols
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import TopParameters

# Where the slow variables stop being usable: (W, Theta) are singular at sin Theta = 0 and W = 0.  The
# thresholds are far above round-off and far below any physically interesting state.
SIN_THETA_MIN = 1e-3
W_MIN = 1e-3
# Half-width of the band around U = 0 in which the one-sided dry fields are sampled after a crossing has been
# located: the field there is U/|U| times a smooth function, so any small offset gives the one-sided limit.
SIDE_OFFSET = 1e-8
SLIDING_REASON = "reached the sliding set U = 0"
SECOND_ORDER_REASON = "left the domain of the second-order drift: c_theta omega0 > |U| / 2"


@dataclass
class AveragedSolution:
    """The averaged slow motion on t (NaN after a stop, except (W, Theta) at rest while sliding)."""

    t: np.ndarray
    W: np.ndarray
    theta: np.ndarray
    log_a: np.ndarray  # ln of the amplitude measure `amplitude`
    amplitude: str
    h: np.ndarray  # nutation energy implied by (W, Theta, a)
    energy: np.ndarray  # E = E0(W, Theta) + h
    jellett: np.ndarray  # L(W, Theta)
    U: np.ndarray  # slip of P at the precession
    stop_reason: str = "reached end"
    t_stop: float | None = None
    events: list = field(default_factory=list)  # (t, description) of U = 0 crossings and the like
    c_theta: np.ndarray | None = None  # theta's oscillation amplitude implied by h, any measure

    @property
    def a(self) -> np.ndarray:
        return np.exp(self.log_a)


# ------------------------------------------------------------------------------------------ CasADi pieces
_STEPPERS: dict = {}
_DIAG: dict = {}


ORDERS = (1, 2)  # order in the amplitude of the drift of (W, Theta): 1 = zero amplitude, 2 = through O(c^2)


def _rates_sx(model, amplitude, y, p4, order=1):
    """(dW, dTheta, d ln a)/dtau / eps at y = (W, Theta, ln a).  order 2 adds the O(c^2) drift of (W, Theta)
    (`model.averaged`), with c^2 the theta-amplitude squared implied by a; the growth rate is O(c^0) in both."""
    ex = averaged_field(model).expressions(y[0], y[1], p4)
    W_rate, theta_rate = ex["W"], ex["theta"]
    if order == 2:
        c_sq = theta_amplitude_squared(amplitude, ca.exp(y[2]), ex["V2"], ex["mass"], ex["omega0"])
        W_rate, theta_rate = W_rate + c_sq * ex["W_c2"], theta_rate + c_sq * ex["theta_c2"]
    return ca.vertcat(W_rate, theta_rate, ex[f"c_{amplitude}"]), ex


def _stepper(model: str, amplitude: str, rtol: float, atol: float, order: int = 1):
    """One CVODES integrator over unit time with the interval length T as a parameter (time rescaled).

    A single integrator then serves every output interval and every bisection step of an event search,
    instead of building a new one per interval.
    """
    key = (model, amplitude, rtol, atol, order)
    if key not in _STEPPERS:
        y = ca.SX.sym("y", 3)
        pp = ca.SX.sym("p", 6)  # lam, alpha, mu, rho, eps, T
        rates, _ = _rates_sx(model, amplitude, y, pp[:4], order)
        dae = {"x": y, "p": pp, "ode": pp[5] * pp[4] * rates}
        opts: dict[str, Any] = {
            "abstol": atol,
            "reltol": rtol,
            "max_num_steps": 1000,
            "linear_multistep_method": "adams",
            "disable_internal_warnings": True,
        }
        _STEPPERS[key] = ca.integrator(f"averaged_{model}_{amplitude}", "cvodes", dae, 0.0, 1.0, opts)
    return _STEPPERS[key]


def _grid_dae(model: str, amplitude: str, order: int = 1):
    """The ODE dict in the full system's time, p = (lam, alpha, mu, rho, eps), for integrators with output grids."""
    key = ("grid", model, amplitude, order)
    if key not in _STEPPERS:
        y = ca.SX.sym("y", 3)
        pp = ca.SX.sym("p", 5)
        rates, _ = _rates_sx(model, amplitude, y, pp[:4], order)
        _STEPPERS[key] = {"x": y, "p": pp, "ode": pp[4] * rates}
    return _STEPPERS[key]


def _diagnostics(model: str, amplitude: str, order: int = 1):
    """Function (W, Theta, ln a, p4) -> rates (3), U, dU/d(W, Theta), L, E0, V2, omega0^2, vertical spin."""
    key = (model, amplitude, order)
    if key not in _DIAG:
        W, T, p = top_symbols()
        log_a = ca.SX.sym("log_a")
        rates, ex = _rates_sx(model, amplitude, ca.vertcat(W, T, log_a), p, order)
        pq = precession_quantities(W, T, p)
        E0 = effective_potential(T, pq.u, pq.ups, p[0])
        U = pq.slip_U
        _DIAG[key] = ca.Function(
            "avg_diag",
            [W, T, log_a, p],
            [rates, U, ca.gradient(U, ca.vertcat(W, T)), pq.jellett, E0, pq.V2, pq.omega0_sq, pq.spin_r],
        )
    return _DIAG[key]


def _h_from_amplitude(amplitude, a, V2, omega0_sq):
    """Nutation energy h from the measure a (inverse of the definitions in `model.averaged`)."""
    return {"theta": 0.5 * V2 * a**2, "paper": 0.5 * omega0_sq * a**2, "energy": a, "action": a * np.sqrt(omega0_sq)}[
        amplitude
    ]


def integrate_averaged(
    model,
    W0,
    theta0,
    c0,
    *,
    lam,
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    eps,
    t_grid,
    amplitude="theta",
    sliding="rest",
    guard=None,
    rtol=1e-12,
    atol=1e-13,
    order=1,
) -> AveragedSolution:
    """Integrate the averaged slow system (first order in eps) from (W0, Theta0, a = c0) over t_grid (increasing).

    order 1: (W, Theta) drift at their zero-amplitude rates; order 2: with the O(c^2) drift at the current
    amplitude (`averaged_rates(..., c=)`).  The amplitude grows at its leading-order rate in both.  For laws
    with a kink at zero slip the O(c^2) term needs c omega0 << |U|: an order-2 run stops where
    c_theta omega0 > |U| / 2 (reason "left the domain of the second-order drift ...").

    c0 is the initial value of the amplitude measure `amplitude` ("theta", "paper", "energy" or "action", see
    `model.averaged`).  Time is the full system's (dW/dt = eps F_W, ...), so the result compares directly with
    a full simulation at the same eps.

    Stops (remaining points NaN, reason in `stop_reason`) where sin Theta or W comes within 1e-3 of zero or
    the rates are not finite.  Dry friction at U = 0: with sliding="rest" (default) an attracting crossing
    puts the motion on the sliding set, where (W, Theta) stay at the rolling precession reached (Filippov) and
    the amplitude is NaN (undefined there); sliding="stop" stops instead.  The stop reason starts with
    "reached the sliding set U = 0" either way.  Crossings that the field pushes through are continued and
    listed in `events`.

    guard: optional dict of tighter limits that also stop the run (reason "left the guarded region: ..."):
    "sin_theta" (min |sin Theta|), "U" (min |U|), "spin" (min |vertical spin|), "c_theta" (max theta amplitude).
    """
    check_amplitude(amplitude)
    if sliding not in ("rest", "stop"):
        raise AnalysisError(f"sliding must be 'rest' or 'stop'; got {sliding!r}", "sliding")
    law = get_friction_law(model)
    top = TopParameters(lam, alpha, mu, rho, eps)
    p4 = [top.lam, top.alpha, top.mu, top.rho]
    t = np.asarray(t_grid, dtype=float)
    if t.ndim != 1 or len(t) < 1 or np.any(np.diff(t) <= 0):
        raise AnalysisError("t_grid must be a non-empty increasing 1-D array", "t_grid")
    if not c0 > 0:
        raise AnalysisError(f"c0 must be a positive amplitude; got {c0!r}", "c0")
    if order not in ORDERS:
        raise AnalysisError(f"order must be one of {ORDERS}; got {order!r}", "order")
    step = _stepper(law.name, amplitude, rtol, atol, order)
    grid_dae = _grid_dae(law.name, amplitude, order)
    # A few hundred Adams steps cover a thousand smooth output intervals; chattering on a discontinuity of the
    # dry field exhausts any budget, so keep it small and let the event location below take over.
    grid_opts = {
        "abstol": atol,
        "reltol": rtol,
        "max_num_steps": 3000,
        "linear_multistep_method": "adams",
        "disable_internal_warnings": True,
    }
    diag = _diagnostics(law.name, amplitude, order)
    kink_at_slip = order == 2 and "slip" in law.not_differentiable_at
    jump_at_slip = "slip" in law.discontinuous_at  # dry friction: the slow field has the factor U/|U|
    pvec = p4 + [top.eps]

    def advance(y, dt):
        return np.array(step(x0=y, p=pvec + [dt])["xf"]).ravel()

    def info(y):
        rates, U, gU, L, E0, V2, w2, _spin = diag(y[0], y[1], y[2], p4)
        return np.array(rates).ravel(), float(U), np.array(gU).ravel(), float(L), float(E0), float(V2), float(w2)

    guard = dict(guard or {})

    def guarded(W, T, la, U, V2, w2, spin):
        """Boolean array: inside the guard (vectorised over rows)."""
        ok = np.ones(np.broadcast(W, T, la, U, V2, w2, spin).shape, dtype=bool)
        if "sin_theta" in guard:
            ok &= np.abs(np.sin(T)) >= guard["sin_theta"]
        if "U" in guard:
            ok &= np.abs(U) >= guard["U"]
        if "spin" in guard:
            ok &= np.abs(spin) >= guard["spin"]
        if "c_theta" in guard:
            ok &= np.sqrt(2 * _h_from_amplitude(amplitude, np.exp(la), V2, w2) / V2) <= guard["c_theta"]
        return ok

    def second_order_applies(la, U, V2, w2):
        """c_theta omega0 <= |U| / 2: the slip keeps its sign over the nutation, the O(c^2) term exists."""
        c_theta = np.sqrt(2 * _h_from_amplitude(amplitude, np.exp(la), V2, w2) / V2)
        return c_theta * np.sqrt(w2) <= 0.5 * np.abs(U)

    def bad(y):
        if not np.all(np.isfinite(y)):
            return "left the domain: state not finite"
        if abs(np.sin(y[1])) < SIN_THETA_MIN:
            return "left the domain: sin(Theta) = 0"
        if abs(y[0]) < W_MIN:
            return "left the domain: W = 0"
        r, U, _g, _L, _E0, V2, w2, spin = (np.array(v).ravel() for v in diag(y[0], y[1], y[2], p4))
        if not np.all(np.isfinite(r)):
            return "left the domain: averaged rates not finite"
        if kink_at_slip and not second_order_applies(y[2], U, V2, w2).all():
            return SECOND_ORDER_REASON
        with np.errstate(all="ignore"):
            if guard and not guarded(y[0], y[1], y[2], U, V2, w2, spin).all():
                return f"left the guarded region {guard}"
        return None

    def first_event(y_start, rows):
        """Index of the first output row that leaves the domain or lies across U = 0 from the start."""
        sign = np.sign(info(y_start)[1])
        with np.errstate(all="ignore"):
            outs = diag.map(len(rows))(
                rows[:, 0].reshape(1, -1), rows[:, 1].reshape(1, -1), rows[:, 2].reshape(1, -1), np.reshape(p4, (-1, 1))
            )
            rates, U = np.array(outs[0]), np.array(outs[1]).ravel()
            ok = (
                np.all(np.isfinite(rows), axis=1)
                & (np.abs(np.sin(rows[:, 1])) >= SIN_THETA_MIN)
                & (np.abs(rows[:, 0]) >= W_MIN)
                & np.all(np.isfinite(rates), axis=0)
                & (np.sign(U) == sign)
            )
            V2, w2, spin = (np.array(outs[i]).ravel() for i in (5, 6, 7))
            if guard:
                ok &= guarded(rows[:, 0], rows[:, 1], rows[:, 2], U, V2, w2, spin)
            if kink_at_slip:
                ok &= second_order_applies(rows[:, 2], U, V2, w2)
        return int(np.argmin(ok)) if not ok.all() else len(rows)

    def careful(y, t_now, t_next):
        """One output interval with event location: ("ok", y), ("cross", y, t), ("slide", y, t), ("fail", why, t)."""
        sign = np.sign(info(y)[1])
        dt = t_next - t_now

        def fine(h):
            try:
                z = advance(y, h)
            except RuntimeError:
                check_interrupt()
                return None
            return z if bad(z) is None and np.sign(info(z)[1]) == sign else None

        z = fine(dt)
        if z is not None:
            return ("ok", z)
        # last good time: safeguarded Newton on U(t) (U'(t) = grad U . field is at hand), bisection where the
        # Newton step leaves the bracket; a failed trial costs a full CVODES budget, so few trials matter
        lo, hi, y_lo = 0.0, dt, y
        for _ in range(100):
            r_lo, U_lo, g_lo, *_ = info(y_lo)
            # |U| ~ 1e-9: on the rolling curve to far better than the averaged theory itself can tell
            if abs(U_lo) < 1e-9 or hi - lo < 1e-13 * max(1.0, abs(t_now)):
                break
            dU = top.eps * float(np.dot(g_lo, r_lo[:2]))  # the rates are per eps
            newton = lo - U_lo / dU if dU != 0 else np.nan
            mid = newton if lo < newton < hi else 0.5 * (lo + hi)
            z = fine(mid)
            if z is not None:
                lo, y_lo = mid, z
            else:
                hi = mid
                if mid == newton:  # overshot: fall back to the midpoint next time
                    z = fine(0.5 * (lo + hi))
                    if z is not None:
                        lo, y_lo = 0.5 * (lo + hi), z
                    else:
                        hi = 0.5 * (lo + hi)
        y_c = y_lo
        t_c = t_now + lo
        _r, U_c, gU, *_ = info(y_c)
        if abs(U_c) > 1e-6:  # not at the rolling curve: a genuine exit from the domain
            try:
                why = bad(advance(y, hi)) or "integrator failed"
            except RuntimeError as exc:
                check_interrupt()
                why = integrator_failure(exc, 100)
            return ("fail", why, t_c, y_c)
        s = np.sign(U_c) if U_c != 0 else sign
        n = gU / np.dot(gU, gU)
        other = y_c.copy()
        other[:2] += (-U_c - s * SIDE_OFFSET) * n
        if not jump_at_slip:
            events.append((t_c, "crossed U = 0 (slow drift continuous there)"))
            return ("cross", other, t_c)
        ours = y_c.copy()
        ours[:2] += (-U_c + s * SIDE_OFFSET) * n
        dU_ours = float(np.dot(gU, info(ours)[0][:2]))
        dU_other = float(np.dot(gU, info(other)[0][:2]))
        if s * dU_other < 0 and s * dU_ours < 0:  # both sides push across in the same direction
            events.append((t_c, "crossed U = 0 (dry friction: both sides push the same way)"))
            return ("cross", other, t_c)
        events.append((t_c, f"sliding on U = 0 (dU/dt = {dU_ours:.3g} before, {dU_other:.3g} beyond)"))
        return ("slide", y_c, t_c)

    Y = np.full((len(t), 3), np.nan)
    y = np.array([W0, theta0, np.log(c0)], dtype=float)
    reason, t_stop = "reached end", None
    events: list = []
    first = bad(y)
    if first:
        reason, t_stop = first, float(t[0])
    else:
        Y[0] = y
        k, t_now = 0, float(t[0])
        span = len(t) - 1
        while k < len(t) - 1:
            # fast path: one CVODES run over many output times (keeps its step history); on failure halve
            # the span, and at a single interval locate the event
            m = min(span, len(t) - 1 - k)
            if jump_at_slip:
                # heading for U = 0, where the dry field jumps: stop the fast run short of the predicted
                # arrival instead of letting CVODES chatter there
                r_now, U_now, g_now, *_ = info(y)
                dU = top.eps * float(np.dot(g_now, r_now[:2]))
                if U_now * dU < 0:
                    t_hit = t_now - 0.8 * U_now / dU
                    m = min(m, max(1, int(np.searchsorted(t, t_hit)) - 1 - k))
            try:
                integ = ca.integrator("avg_grid", "cvodes", grid_dae, t_now, list(t[k + 1 : k + 1 + m]), grid_opts)
                rows = np.array(integ(x0=y, p=pvec)["xf"]).T
                j = first_event(y, rows)
            except RuntimeError:
                check_interrupt()
                rows, j = None, -1
            if rows is None and m > 1:
                span = max(1, m // 2)
                continue
            span = len(t) - 1
            if j > 0 and rows is not None:
                Y[k + 1 : k + 1 + j] = rows[:j]
                y, t_now, k = rows[j - 1], float(t[k + j]), k + j
                continue
            status = careful(y, t_now, float(t[k + 1]))
            if status[0] == "ok":
                y, t_now, k = status[1], float(t[k + 1]), k + 1
                Y[k] = y
            elif status[0] == "cross":
                y, t_now = status[1], status[2]
            elif status[0] == "slide":
                t_stop = status[2]
                reason = f"{SLIDING_REASON} at t = {t_stop:.6g}"
                if sliding == "rest":
                    reason += ": (W, Theta) at rest at the rolling precession (Filippov), amplitude undefined"
                    Y[k + 1 :] = [status[1][0], status[1][1], np.nan]
                break
            else:
                reason, t_stop = status[1], status[2]
                break

    # derived quantities along the solution
    n = len(t)
    log_a_known = np.nan_to_num(Y[:, 2], nan=0.0)  # the diagnostics used below do not depend on it
    outs = diag.map(n)(
        Y[:, 0].reshape(1, -1), Y[:, 1].reshape(1, -1), log_a_known.reshape(1, -1), np.reshape(p4, (-1, 1))
    )
    U, L, E0, V2, w2 = (np.array(outs[i]).ravel() for i in (1, 3, 4, 5, 6))
    with np.errstate(all="ignore"):
        a = np.exp(Y[:, 2])
        h = _h_from_amplitude(amplitude, a, V2, w2)
        c_theta = np.sqrt(2 * h / V2)
    return AveragedSolution(t, Y[:, 0], Y[:, 1], Y[:, 2], amplitude, h, E0 + h, L, U, reason, t_stop, events, c_theta)


__all__ = ["AveragedSolution", "integrate_averaged", "ORDERS", "SLIDING_REASON", "SECOND_ORDER_REASON"]
