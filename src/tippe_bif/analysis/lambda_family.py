"""The rolling family at fixed Jellett constant L continued in lam (`lambda_continuation`), and its special points.

The rolling family (rolling = 0, L = L0) in (W, Theta, lam), traced in y = (W, cos Theta, lam).  Theta = 0 and
Theta = pi are the vertical states: the family ends there on a BP (it meets the branch of vertical spinning
states); folds in lam are LP; nutation stability changes HB.  `family_special_points` labels them (also for the
family continued in another parameter, `parameter_space.continuation`); the seeds are the sign changes of
L - L0 on the closed-form no-slip curve over a (lam, Theta) grid.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.analysis.slow_functions import slow_functions, vertical_chart_functions
from tippe_bif.analysis.tracing import (
    LAMBDA_CONTINUATION_SETTINGS,
    check_lam_range,
    evaluate_along,
    stability_change,
    stable_flags,
    trace_new_branches,
    with_step_control,
)
from tippe_bif.curve import CurvePoint
from tippe_bif.display import CurveBranch, CurveList
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import takes_top
from tippe_bif.numerics import ContinuationProblem


@takes_top
@honour_interrupts()
def lambda_continuation(
    model,
    *,
    L,
    lam_range=(0.6, 1.5),
    alpha,
    mu,
    rho,
    W_max=20.0,
    amplitude="paper",
    seeds_per_lambda=61,
    lambda_seeds=13,
    continuation=None,
) -> list[CurveBranch]:
    """The rolling-precession family at fixed Jellett constant L, continued in lam over lam_range.

    Equations rolling = 0 and L(W, Theta, lam) = L, solved in the unknowns (W, cos Theta, lam): in cos Theta
    the family reaches the vertical states cos Theta = +-1 transversally (in Theta it would turn back there
    by the reflection Theta -> -Theta).  An end on the vertical is labelled BP: there the family meets the
    branch of vertical spinning states.  Folds in lam are LP, nutation stability changes HB.  Only laws
    without pivot torque have rolling equilibria; for Contensou friction this raises ValueError.
    """
    law = get_friction_law(model)
    if law.has_pivot_torque:
        raise AnalysisError(f"model {law.name!r} has no rolling equilibria to continue (no Jellett integral)", "law")
    lo, hi = check_lam_range(lam_range, alpha, mu, rho)
    params = {"alpha": alpha, "mu": mu, "rho": rho, "L": float(L)}
    sf = slow_functions(law.name, lam=None, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
    nutation_known = "slip" not in law.discontinuous_at
    F, tests = _rolling_family_functions(law.name, alpha, mu, rho, amplitude)
    problem = ContinuationProblem(
        F,
        tests,
        parameter_index=2,
        detect_bp=True,
        bounds=([-W_max, -1.0, lo], [W_max, 1.0, hi]),
        scale=[1.0, 0.2, 0.2],
        parameters=[float(L)],
    )
    seeds = [
        np.array([W, np.cos(t), lam])
        for W, t, lam in _family_seeds(sf, L, lo, hi, seeds_per_lambda, lambda_seeds, W_max)
    ]
    branches = []
    settings = with_step_control(LAMBDA_CONTINUATION_SETTINGS, continuation)
    for br in trace_new_branches(problem, seeds, [], settings=settings):
        Y = br.x
        X = np.column_stack([Y[:, 0], np.arccos(np.clip(Y[:, 1], -1, 1)), Y[:, 2]])
        sigma = evaluate_along(sf, "sigma", X)
        growth_vals = evaluate_along(sf, "growth", X) if nutation_known else np.full(len(X), -np.inf)
        stable = stable_flags(sigma, growth_vals)
        pts = family_special_points(br, stable, lambda sp: {"lam": float(sp.x[2]), "L": float(L)})
        branches.append(
            CurveBranch(
                kind="rolling family",
                model=law.name,
                W=X[:, 0],
                theta=X[:, 1],
                stable=stable,
                special_points=pts,
                stop_reasons=br.stop_reasons,
                closed=br.closed,
                lam=X[:, 2],
                params=params,
                indicators={"sigma": sigma, "growth": growth_vals},
            )
        )
    return CurveList(branches)


def family_special_points(br, stable, where) -> tuple[CurvePoint, ...]:
    """The special points of a traced rolling family in y = (W, cos Theta, q) as CurvePoints.

    An end on the vertical (cos Theta = +-1) is a BP: there the family meets the branch of vertical spinning
    states; the growth rate's zero at a vertical state belongs to that BP, not to an HB.  where(sp) gives the
    point's lam and L (and any other parameter values, kept in CurvePoint.parameters)."""
    pts = []
    for sp in br.special_points:
        label, x_cos = sp.label, float(sp.x[1])
        at_vertical = abs(abs(x_cos) - 1) < 1e-12
        if label == "HB" and abs(abs(x_cos) - 1) < 1e-6:
            continue  # the growth rate's zero at the vertical state belongs to the BP there
        if label == "EP" and at_vertical:
            label = "BP"
            note = "meets the upright vertical state" if x_cos > 0 else "meets the inverted vertical state"
        else:
            note = sp.note
        change = stability_change(stable, sp.index)
        at = where(sp)
        pts.append(
            CurvePoint(
                label=label,
                W=float(sp.x[0]),
                theta=float(np.arccos(np.clip(x_cos, -1, 1))),
                test_value=float(sp.test_value),
                note="; ".join(v for v in (note, change) if v),
                lam=at.get("lam"),
                L=at.get("L"),
                index=int(sp.index),
                stability_change=change,
                parameters={k: v for k, v in at.items() if k not in ("lam", "L")},
            )
        )
    return tuple(pts)


@functools.lru_cache(maxsize=32)
def _rolling_family_functions(law_name, alpha, mu, rho, amplitude):
    """F(y, L0) = (rolling, L - L0) in y = (W, cos Theta, lam) and the HB test, built once per law and top.

    L0 is F's parameter input: every family of a sweep in L shares these Functions, and so the continuation
    core's compiled kernels (`ContinuationProblem`, parameters=[L0])."""
    sf = slow_functions(law_name, lam=None, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
    vc = vertical_chart_functions(alpha)
    y, L0 = ca.SX.sym("y", 3), ca.SX.sym("L0")
    F = ca.Function("rolling_family", [y, L0], [ca.vertcat(vc["rolling"](y), vc["L"](y) - L0)])
    tests = {}
    if "slip" not in get_friction_law(law_name).discontinuous_at:
        # the nutation growth rate as a function of y = (W, cos Theta, lam); a CasADi Function, evaluated in place
        # by the core (a Python callable would cost a DM conversion per point)
        theta_of_y = ca.acos(ca.fmin(ca.fmax(y[1], -1.0), 1.0))
        tests["HB"] = ca.Function("HB_y", [y], [sf["growth"](ca.vertcat(y[0], theta_of_y, y[2]))])
    return F, tests


def _family_seeds(sf, L, lo, hi, n_theta, n_lam, W_max):
    """Points of the rolling family with Jellett constant L, found on a (lam, Theta) grid, both signs of W.

    On the no-slip curve W^2 = 1/den (only used to seed Newton); L is evaluated on the whole grid in one mapped
    call and the seeds are the sign changes of L - L0 between neighbouring Theta, ordered by lam, sign, Theta."""
    lams = np.linspace(lo, hi, n_lam)
    th = np.linspace(1e-3, np.pi - 1e-3, n_theta)
    alpha = sf.params["alpha"]
    den = (1 - lams[:, None]) * np.cos(th)[None, :] + lams[:, None] * alpha
    signs = np.array([1.0, -1.0])
    with np.errstate(all="ignore"):
        W = signs[None, :, None] / np.sqrt(den)[:, None, :]  # (lam, sign, Theta)
    ok = np.isfinite(W) & (np.abs(W) < W_max)
    vals = np.full(W.shape, np.nan)
    if ok.any():
        TH = np.broadcast_to(th, W.shape)
        LAM = np.broadcast_to(lams[:, None, None], W.shape)
        Z = np.column_stack([W[ok], TH[ok], LAM[ok]])
        vals[ok] = np.asarray(sf["L"].map(len(Z))(Z.T)).ravel() - L
    a, b = vals[..., :-1], vals[..., 1:]
    with np.errstate(invalid="ignore"):
        change = np.isfinite(a) & np.isfinite(b) & (a * b <= 0) & (a != b)
    seeds = []
    for i, j, k in zip(*np.nonzero(change)):
        lam, sign, ak, bk = lams[i], signs[j], a[i, j, k], b[i, j, k]
        t = th[k] + (th[k + 1] - th[k]) * ak / (ak - bk)
        seeds.append((sign / np.sqrt((1 - lam) * np.cos(t) + lam * alpha), t, lam))
    return seeds
