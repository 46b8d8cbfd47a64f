"""Validation of first-order averaging: the averaged slow system integrated in time against the full motion.

`validate_averaging` runs, per start, the full Euler-angle equations from a regular precession (W0, Theta0)
with a nutation Omega_x = c0 omega0, projects them onto (W, Theta, a) once per nutation period (at the same
phase), integrates the averaged system from the same slow state (`tippe_bif.analysis.averaged_motion`), and
reports the differences as tidy rows plus time series for plotting.  Everything is deterministic (no random
starts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tippe_bif.analysis.averaged_motion import SLIDING_REASON, AveragedSolution, integrate_averaged
from tippe_bif.analysis.projection import project, stroboscopic_samples
from tippe_bif.analysis.simulation import simulate
from tippe_bif.defaults import SEED_TOP
from tippe_bif.model.averaged import check_amplitude, evaluate_field
from tippe_bif.model.equations import regular_precession_state
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import TopParameters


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


def valid_until(
    model, sol: AveragedSolution, *, lam, alpha=SEED_TOP["alpha"], mu=SEED_TOP["mu"], rho=SEED_TOP["rho"]
) -> float:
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
    model,
    *,
    lam,
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    eps=SEED_TOP["eps"],
    t_max=None,
    c0=DEFAULT_C0,
    n=3,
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
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    eps=SEED_TOP["eps"],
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
    check_amplitude(amplitude)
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
