"""Validation of first-order averaging: the averaged slow system integrated in time against the full motion.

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

`validate_averaging` runs, per start, the full Euler-angle equations from a regular precession (W0, Theta0)
with a nutation Omega_x = c0 omega0, projects them onto (W, Theta, a) once per nutation period (at the same
phase), integrates the averaged system from the same slow state, and reports the differences as tidy rows
plus time series for plotting.  Everything is deterministic (no random starts).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from tippe_bif.analysis.projection import project, stroboscopic_samples
from tippe_bif.analysis.simulation import simulate
from tippe_bif.interrupt import check_interrupt
from tippe_bif.model.averaged import AMPLITUDE_MEASURES, averaged_field, evaluate_field, theta_amplitude_squared
from tippe_bif.model.equations import regular_precession_state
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


# ------------------------------------------------------------------------------------------ integration
def integrate_averaged(
    model,
    W0,
    theta0,
    c0,
    *,
    lam,
    alpha=0.2,
    mu=2.25,
    rho=0.07,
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
    if amplitude not in AMPLITUDE_MEASURES:
        raise ValueError(f"amplitude must be one of {AMPLITUDE_MEASURES}; got {amplitude!r}")
    if sliding not in ("rest", "stop"):
        raise ValueError(f"sliding must be 'rest' or 'stop'; got {sliding!r}")
    law = get_friction_law(model)
    top = TopParameters(lam, alpha, mu, rho, eps)
    p4 = [top.lam, top.alpha, top.mu, top.rho]
    t = np.asarray(t_grid, dtype=float)
    if t.ndim != 1 or len(t) < 1 or np.any(np.diff(t) <= 0):
        raise ValueError("t_grid must be a non-empty increasing 1-D array")
    if not c0 > 0:
        raise ValueError(f"c0 must be a positive amplitude; got {c0!r}")
    if order not in ORDERS:
        raise ValueError(f"order must be one of {ORDERS}; got {order!r}")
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
                why = f"integrator failed: {str(exc).splitlines()[0][:100]}"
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


# ------------------------------------------------------------------------------------------ validation
@dataclass
class ValidationResult:
    """rows: one dict per start (tidy: model, lam, start, W0, theta0, c0, eps, t_end, max_dW, max_dTheta,
    max_dlnc, final_dW, final_dTheta, final_dlnc, stop_full, stop_avg, ...).

    series: one dict per start, keys "t_full", "W_full", "theta_full", "c_full", "E_full", "L_full" (the full
    motion projected onto the slow variables, once per nutation period at theta's maxima), "t_avg", "W_avg",
    "theta_avg", "c_avg", "E_avg", "L_avg" (the averaged solution), "start", "stop_full", "stop_avg", and
    "t_raw", "theta_raw" (the nutation angle itself, to show the fast oscillation).  c is the measure
    `amplitude` of the call.
    """

    rows: list[dict]
    series: list[dict]


# Candidate starts over the plotting window (W in [-3, 3], Theta in (0, pi)); the defaults are picked from
# them by where the averaged motion stays valid, then spread by farthest-point selection.
_CANDIDATE_W = (-2.6, -1.8, -1.1, -0.7, 0.7, 1.1, 1.8, 2.6)
_CANDIDATE_THETA = (0.35, 0.8, 1.25, 1.7, 2.15, 2.6)
DEFAULT_C0 = 0.05
C_RESOLVED = 10.0  # ln c is compared where both amplitudes exceed C_RESOLVED * eps (see _compare_one)
DEFAULT_T_MAX_SLOW = 3.0  # t_max = this / eps: a few slow time units


def valid_until(model, sol: AveragedSolution, *, lam, alpha=0.2, mu=2.25, rho=0.07) -> float:
    """Time up to which an averaged solution stays where the comparison with the full motion is meaningful.

    Beyond it: a stop (domain exit, sliding set), |sin Theta| < 0.15 (the nutation of amplitude c must not
    reach the vertical), a theta amplitude above 0.3 (first order in c), and for laws with a kink |U| < 0.2
    (the slip oscillates by O(c) with the nutation; the law must not see its kink within a period) and, for
    Contensou, a vertical spin below 0.2 likewise.
    """
    law = get_friction_law(model)
    ok = np.isfinite(sol.W) & np.isfinite(sol.theta) & np.isfinite(sol.log_a)
    with np.errstate(invalid="ignore"):
        assert sol.c_theta is not None  # filled by every averaged run
        ok &= (np.abs(np.sin(sol.theta)) >= 0.15) & (sol.c_theta <= 0.3)
        if law.not_differentiable_at:
            ok &= np.abs(sol.U) >= 0.2
        if "spin" in law.not_differentiable_at:
            ok &= np.abs(evaluate_field(law.name, sol.W, sol.theta, [lam, alpha, mu, rho])["spin_r"]) >= 0.2
    if not ok[0]:
        return float(sol.t[0])
    last = len(ok) - 1 if ok.all() else int(np.argmin(ok)) - 1
    return float(sol.t[last])


def _guard(law):
    g = {"sin_theta": 0.15, "c_theta": 0.3}
    if law.not_differentiable_at:
        g["U"] = 0.2
    if "spin" in law.not_differentiable_at:
        g["spin"] = 0.2
    return g


def default_starts(
    model, *, lam, alpha=0.2, mu=2.25, rho=0.07, eps=0.05, t_max=None, c0=DEFAULT_C0, n=3
) -> list[tuple[float, float, float]]:
    """n starts (W0, Theta0, c0) spread over the window whose averaged motion stays in the theory's domain.

    Candidates on a grid over W in [-2.6, 2.6], Theta in [0.35, 2.6] (the nutation frequency kept away from
    |W|, where the turning velocity of G resonates with the nutation) are ranked by `valid_until` of their
    averaged motion over t_max; the first start is the longest-valid one, the others are the farthest (in
    (W/3, Theta/pi)) from those already chosen among the candidates valid at least half as long.
    """
    law = get_friction_law(model)
    t_max = DEFAULT_T_MAX_SLOW / eps if t_max is None else float(t_max)
    grid = np.linspace(0.0, t_max, 61)
    scored = []
    for W0 in _CANDIDATE_W:
        for th0 in _CANDIDATE_THETA:
            ev = evaluate_field(law.name, W0, th0, [lam, alpha, mu, rho])
            if not all(np.isfinite(float(ev[k])) for k in ("W", "theta", "c_theta", "omega0")):
                continue
            if abs(abs(W0) - float(ev["omega0"])) < 0.15:
                continue
            sol = integrate_averaged(
                law.name,
                W0,
                th0,
                c0,
                lam=lam,
                alpha=alpha,
                mu=mu,
                rho=rho,
                eps=eps,
                t_grid=grid,
                amplitude="theta",
                sliding="stop",
                guard=_guard(law),
            )
            scored.append((W0, th0, valid_until(law.name, sol, lam=lam, alpha=alpha, mu=mu, rho=rho)))
    best = max((s[2] for s in scored), default=0.0)
    if best <= 0:
        return []
    pool = [s for s in scored if s[2] >= 0.5 * best]
    chosen = [max(pool, key=lambda s: s[2])]
    scale = np.array([1 / 3.0, 1 / np.pi])
    while len(chosen) < min(n, len(pool)):

        def gap(s):
            return min(np.linalg.norm((np.array(s[:2]) - np.array(c[:2])) * scale) for c in chosen)

        chosen.append(max((s for s in pool if s not in chosen), key=gap))
    return [(float(W0), float(th0), float(c0)) for W0, th0, _ in chosen]


_DIFFERENCE_KEYS = (
    "n_samples",
    "t_end",
    "max_dW",
    "max_dTheta",
    "max_dlnc",
    "final_dW",
    "final_dTheta",
    "final_dlnc",
    "t_resolved",
    "max_dlnc_resolved",
)


def _differences(ts, Ws, Ts, las, sol: AveragedSolution, eps: float, amplitude: str) -> dict:
    """Full minus averaged at the full run's once-per-period samples, over the span both runs cover."""
    # the averaged solution is smooth on a grid 1e-3 t_max fine, so linear interpolation adds ~(eps dt)^2,
    # far below what is measured
    ok_avg = np.isfinite(sol.W) & np.isfinite(sol.log_a)
    t_end_avg = sol.t[ok_avg][-1] if ok_avg.any() else 0.0
    # (W, Theta) are compared wherever both exist; ln c where the projected nutation energy is positive too
    # (it is clipped at 0 once the free nutation has decayed into the O(eps) forced motion)
    mask = (ts <= t_end_avg) & np.isfinite(Ws) & np.isfinite(Ts)
    if not mask.any():
        return {k: (0 if k == "n_samples" else np.nan) for k in _DIFFERENCE_KEYS}
    dW = Ws[mask] - np.interp(ts[mask], sol.t[ok_avg], sol.W[ok_avg])
    dT = Ts[mask] - np.interp(ts[mask], sol.t[ok_avg], sol.theta[ok_avg])
    dl = las[mask] - np.interp(ts[mask], sol.t[ok_avg], sol.log_a[ok_avg])
    dl = np.where(np.isfinite(dl), dl, np.nan)
    # The nutation seen in the full motion carries an O(eps) forced part (friction moves the centre Theta
    # of the oscillation), so first-order averaging predicts ln c only to O(eps/c): where c has decayed
    # to a few eps the comparison says nothing about the theory.  Resolved: both amplitudes >= 10 eps.
    c_f = np.nan_to_num(np.exp(las[mask]), nan=0.0)
    c_a = np.exp(np.interp(ts[mask], sol.t[ok_avg], sol.log_a[ok_avg]))
    res = (np.minimum(c_f, c_a) >= C_RESOLVED * eps) if amplitude in ("theta", "paper") else np.ones_like(c_f, bool)
    return {
        "n_samples": int(mask.sum()),
        "t_end": float(ts[mask][-1]),
        "max_dW": float(np.max(np.abs(dW))),
        "max_dTheta": float(np.max(np.abs(dT))),
        "max_dlnc": float(np.nanmax(np.abs(dl))),
        "final_dW": float(dW[-1]),
        "final_dTheta": float(dT[-1]),
        "final_dlnc": float(dl[-1]),
        "t_resolved": float(ts[mask][res][-1]) if res.any() else float(ts[mask][0]),
        "max_dlnc_resolved": float(np.nanmax(np.abs(dl[res]))) if res.any() else np.nan,
    }


def _compare_one(model, top, W0, th0, c0, t_max, amplitude, samples_per_period):
    ev = evaluate_field(model, W0, th0, top.vector()[:4])
    omega0 = float(ev["omega0"])
    period = 2 * np.pi / omega0
    # the output grid only serves the once-per-period interpolation at Omega_x = 0; 40 points per period put
    # the interpolated crossing time within ~1e-4 of a period of the truth
    t_full = np.arange(0.0, t_max + 0.5 * period / samples_per_period, period / samples_per_period)
    x0 = regular_precession_state(W0, th0, top.lam, omega_x=c0 * omega0)
    traj = simulate(model, x0, top, t_full, chunk=4000)
    slow = project(traj, W0)
    log_a_full = np.log(slow.amplitude[amplitude])
    ts, Ws, Ts, las, Es, Ls = stroboscopic_samples(
        traj.t, traj.column("Omega_x"), slow.W, slow.theta, log_a_full, traj.energy, traj.jellett
    )
    # the averaged runs start from the projected slow state of the full one at t = 0 (W0, Theta0 exactly; the
    # amplitude in the requested measure, equal to c0 for "theta")
    a0 = float(slow.amplitude[amplitude][0])
    t_avg = np.linspace(0.0, t_max, 2001)
    row = {"W0": W0, "theta0": th0, "c0": c0, "eps": top.eps, "omega0": omega0}
    sols = {}
    for order, suffix in ((1, ""), (2, "_o2")):
        sol = integrate_averaged(
            model,
            W0,
            th0,
            a0,
            lam=top.lam,
            alpha=top.alpha,
            mu=top.mu,
            rho=top.rho,
            eps=top.eps,
            t_grid=t_avg,
            amplitude=amplitude,
            order=order,
        )
        sols[order] = sol
        diffs = _differences(ts, Ws, Ts, las, sol, top.eps, amplitude)
        row |= {k + suffix: v for k, v in diffs.items()} | {"stop_avg" + suffix: sol.stop_reason}
    sol = sols[1]
    # how much the slow state actually moved: the errors only mean something against this
    row |= {
        "W_excursion": float(np.nanmax(np.abs(Ws - W0))) if len(Ws) else np.nan,
        "theta_excursion": float(np.nanmax(np.abs(Ts - th0))) if len(Ts) else np.nan,
        "L_drift_full": float(np.nanmax(np.abs(traj.jellett - traj.jellett[0]))),
        "L_drift_avg": float(np.nanmax(np.abs(sol.jellett - sol.jellett[0])))
        if np.isfinite(sol.jellett).any()
        else np.nan,
        "stop_full": traj.stop_reason,
    }
    decim = max(1, len(traj.t) // 4000)
    series = {
        "t_full": ts,
        "W_full": Ws,
        "theta_full": Ts,
        "c_full": np.exp(las),
        "E_full": Es,
        "L_full": Ls,
        "t_avg": sol.t,
        "W_avg": sol.W,
        "theta_avg": sol.theta,
        "c_avg": sol.a,
        "E_avg": sol.energy,
        "L_avg": sol.jellett,
        "W_avg2": sols[2].W,
        "theta_avg2": sols[2].theta,
        "c_avg2": sols[2].a,
        "stop_avg2": sols[2].stop_reason,
        "t_raw": traj.t[::decim],
        "theta_raw": traj.column("theta")[::decim],
        "stop_full": traj.stop_reason,
        "stop_avg": sol.stop_reason,
        "amplitude": amplitude,
    }
    return row, series


def validate_averaging(
    model,
    *,
    lam,
    alpha=0.2,
    mu=2.25,
    rho=0.07,
    eps=0.05,
    starts=None,
    t_max=None,
    amplitude="theta",
    samples_per_period=40,
) -> ValidationResult:
    """Full motion against the averaged slow system from the same slow state, for each start.

    starts      list of (W0, Theta0, c0): regular precession (W0, Theta0) plus nutation Omega_x = c0 omega0
                (c0 is then the theta-amplitude); default: `default_starts` (3 starts spread over the window)
    t_max       default 3/eps (a few slow time units)
    amplitude   the measure compared ("theta" default; "paper", "energy", "action")

    Differences are taken at the full motion's once-per-period samples over the span both runs cover:
    max |dW|, |dTheta|, |d ln c| and their values at the end (full minus averaged).
    """
    law = get_friction_law(model)
    top = TopParameters(lam, alpha, mu, rho, eps)
    if amplitude not in AMPLITUDE_MEASURES:
        raise ValueError(f"amplitude must be one of {AMPLITUDE_MEASURES}; got {amplitude!r}")
    t_max = DEFAULT_T_MAX_SLOW / eps if t_max is None else float(t_max)
    if starts is None:
        starts = default_starts(law.name, lam=top.lam, alpha=top.alpha, mu=top.mu, rho=top.rho, eps=eps, t_max=t_max)
    rows, series = [], []
    for i, (W0, th0, c0) in enumerate(starts):
        row, ser = _compare_one(law.name, top, float(W0), float(th0), float(c0), t_max, amplitude, samples_per_period)
        rows.append({"model": law.name, "lam": top.lam, "start": i} | row)
        series.append(ser | {"start": i, "model": law.name, "lam": top.lam})
    return ValidationResult(rows, series)


__all__ = [
    "AveragedSolution",
    "ValidationResult",
    "integrate_averaged",
    "validate_averaging",
    "default_starts",
    "SLIDING_REASON",
]
