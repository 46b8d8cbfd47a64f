"""The top across parameter space: the rolling family continued in any parameter, and its special points in two.

`continuation` traces the rolling precessions at fixed Jellett constant L (rolling = 0, L(W, Theta) = L) in
y = (W, cos Theta, q), q any one of lam, alpha, mu, rho, or L itself at fixed lam.  lam = the existing
`lambda_continuation` (called as it is, so its results do not change).  The family depends on (lam, alpha, L)
only: continued in mu or rho it is a straight line in q, along which only the nutation growth rate (and so the
HB test and the viscous stability flag) changes.  Stability on every point as in `lambda_continuation`:
sigma < 0 (the slow (W, Theta) flow, the same for viscous and dry friction) and growth < 0 (viscous).

`locus` continues one located special point of that family in a second parameter (AUTO's two-parameter
continuation), starting from the point itself: the point is first located by `continuation` in p1 (LP, BP0,
BPpi), by root finding on the vertical state (LP-BP) or by `boundary_transitions` (transition), and then the
defining system is continued in (p1, p2) with the state:

  BP0 / BPpi  y = (W, p1, p2), Theta = 0 / pi:        rolling = 0, L - L0 = 0
  LP          y = (W, cos Theta, p1, p2):               rolling = 0, L - L0 = 0, fold = 0
  LP-BP       y = (W, p1, p2), Theta = 0 or pi:          rolling = 0, fold = 0   (no L: it is the LP locus's end)
  transition  y = (W, Theta, p1, p2):                   g = dg/dW = dg/dTheta = 0 (g the scaled nutation rate)

L0 is the fixed Jellett constant, or p1/p2 when "L" is varied.  Every point is a corrector solution (|F| <=
1e-12, last Newton step <= 1e-10); the locus's own special points are its folds in p2 (LP, located by the
core), its turns in p1 (sign changes of the tangent, not located) and its ends, with the reason (left the
window; for LP: reached a vertical state, i.e. an LP-BP; W -> +-W_max, i.e. the family's W -> infinity).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.analysis.lambda_family import family_special_points, lambda_continuation
from tippe_bif.analysis.slow_functions import fold_expression, free_slow_functions
from tippe_bif.analysis.tracing import (
    LAMBDA_CONTINUATION_SETTINGS,
    evaluate_along,
    stable_flags,
    trace_from_seeds,
    with_step_control,
)
from tippe_bif.defaults import SEED_TOP
from tippe_bif.display import CurveBranch, CurveList
from tippe_bif.model.evolutionary import jellett_from_cos, rolling_residual_from_cos
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import check_parameter, takes_top
from tippe_bif.numerics import ContinuationProblem

FAMILY_PARAMETERS = ("lam", "alpha", "mu", "rho", "L")  # what the rolling family can be continued in
TOP_PARAMETERS = ("lam", "alpha", "mu", "rho")
DEFAULT_RANGES = {"lam": (0.6, 1.5), "alpha": (0.02, 0.5), "mu": (0.5, 10.0), "rho": (0.0, 0.5), "L": (0.0, 10.0)}
LOCUS_KINDS = ("LP", "BP0", "BPpi", "LP-BP", "transition")
CONVERGED = 1e-10  # every returned point: |F| and the last corrector step below this


def _check_name(vary) -> str:
    if vary not in FAMILY_PARAMETERS:
        raise AnalysisError(f"vary must be one of {', '.join(FAMILY_PARAMETERS)}; got {vary!r}", "vary")
    return vary


def _check_range(name, rng) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in rng)
    except (TypeError, ValueError):
        raise AnalysisError(f"range of {name} must be (min, max); got {rng!r}", "ranges") from None
    if not lo < hi:
        raise AnalysisError(f"range of {name} must satisfy min < max; got {rng!r}", "ranges")
    if name == "L":
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise AnalysisError(f"range of L must be finite; got {rng!r}", "ranges")
    else:
        check_parameter(name, lo), check_parameter(name, hi)
    return lo, hi


def _fixed_values(vary: tuple[str, ...], lam, alpha, mu, rho, L, needs_L=True) -> dict[str, float]:
    """The parameters held fixed, validated; a varied one may be given as well (its start value)."""
    given = {"lam": lam, "alpha": alpha, "mu": mu, "rho": rho, "L": L}
    out = {}
    for name, value in given.items():
        if value is None:
            if name in vary or (name == "L" and not needs_L):
                continue
            raise AnalysisError(f"{name} is required when the family is continued in {' and '.join(vary)}", name)
        out[name] = float(value) if name == "L" else check_parameter(name, value)
    return out


def _symbols(vary: tuple[str, ...], fixed_names: tuple[str, ...]):
    """Symbols of the five family parameters: the varied ones from the unknowns, the fixed ones from p."""
    q = ca.SX.sym("q", len(vary))
    p = ca.SX.sym("p", len(fixed_names))
    values = {n: q[i] for i, n in enumerate(vary)} | {n: p[i] for i, n in enumerate(fixed_names)}
    return q, p, values


@functools.lru_cache(maxsize=32)
def _family_functions(law_name: str, vary: str, amplitude: str):
    """F(y, p) = (rolling, L - L0) in y = (W, cos Theta, q), p = the other four of FAMILY_PARAMETERS (in that
    order), and the HB test (the nutation growth rate, a function of y then p).  Cached, so every family of a
    sweep shares the continuation core's kernels."""
    others = tuple(n for n in FAMILY_PARAMETERS if n != vary)
    q, p, v = _symbols((vary,), others)
    W, x = ca.SX.sym("W"), ca.SX.sym("x")
    y = ca.vertcat(W, x, q)
    F = ca.vertcat(rolling_residual_from_cos(W, x, v["lam"], v["alpha"]), jellett_from_cos(W, x, v["alpha"]) - v["L"])
    tests = {}
    if "slip" not in get_friction_law(law_name).discontinuous_at:
        fs = free_slow_functions(law_name, amplitude=amplitude)
        theta = ca.acos(ca.fmin(ca.fmax(x, -1.0), 1.0))
        growth = fs["growth"](ca.vertcat(W, theta, *(v[n] for n in TOP_PARAMETERS)))
        tests["HB"] = ca.Function("HB_" + vary, [ca.vertcat(y, p)], [growth])
    return ca.Function("rolling_family_" + vary, [y, p], [F]), tests, others


def _closed_form_family(theta, lam, alpha, sign):
    """W = sign/sqrt(den), den = (1 - lam) cos Theta + lam alpha, and its L: exact zeros of `rolling`, used only
    to seed the corrector.  NaN where the family does not exist."""
    c = np.cos(theta)
    den = (1 - lam) * c + lam * alpha
    with np.errstate(all="ignore"):
        W = sign / np.sqrt(np.where(den > 0, den, np.nan))
        L = W * (1 - alpha * c) - (c - alpha) / W
    return W, L


def _family_seeds(vary, lo, hi, fixed, W_max, n_values, n_theta):
    """Points (W, cos Theta, q) of the family at n_values values of q: the sign changes of L - L0 along the
    closed-form no-slip curve, both signs of W, linearly interpolated (the corrector refines them)."""
    th = np.linspace(1e-3, np.pi - 1e-3, n_theta)
    seeds = []
    if vary == "L":  # at fixed lam the closed-form no-slip curve is the family itself: exact seeds, L from it
        for sign in (1.0, -1.0):
            W, L = _closed_form_family(th, fixed["lam"], fixed["alpha"], sign)
            ok = (np.abs(W) < W_max) & (L >= lo) & (L <= hi)
            seeds += [np.array([w, np.cos(t), ell]) for w, t, ell in zip(W[ok], th[ok], L[ok])]
        return seeds
    for q in np.linspace(lo, hi, n_values):
        p = dict(fixed, **{vary: q})
        for sign in (1.0, -1.0):
            W, L = _closed_form_family(th, p["lam"], p["alpha"], sign)
            vals = np.where(np.abs(W) < W_max, L - p["L"], np.nan)
            a, b = vals[:-1], vals[1:]
            with np.errstate(invalid="ignore"):
                change = np.isfinite(a) & np.isfinite(b) & (a * b <= 0) & (a != b)
            for k in np.flatnonzero(change):
                t = th[k] + (th[k + 1] - th[k]) * a[k] / (a[k] - b[k])
                Wt = _closed_form_family(t, p["lam"], p["alpha"], sign)[0]
                seeds.append(np.array([float(Wt), np.cos(t), q]))
    return seeds


def _trace_families(problem, seeds, scale, settings, cover=0.25):
    """Trace every seed not already on a traced branch.  The seeds are interpolated, so near W -> infinity they
    lie off the curve by more than a step: each is corrected onto the curve first, and the distance is measured
    with W relative to max(1, |W|), in which two distinct families at one value of q (the W -> -W mirror, or
    another Theta) stay far apart."""
    hold = len(seeds[0]) - 1 if seeds else None
    near = functools.partial(_near, scale=scale)
    traced: list[np.ndarray] = []
    for br, _ in trace_from_seeds(
        problem, seeds, settings, near=near, cover=cover, traced=traced, hold=hold, correct_first=True
    ):
        yield br


def _near(Y, seed, scale):
    rel = np.array([max(1.0, abs(seed[0]))] + list(scale[1:]))
    return float(np.min(np.linalg.norm((Y - seed) / rel, axis=1)))


def _top_rows(W, theta, params: dict[str, np.ndarray]) -> np.ndarray:
    """Rows (W, Theta, lam, alpha, mu, rho): the arguments of the free slow functions."""
    n = len(W)
    return np.column_stack([W, theta] + [np.broadcast_to(np.asarray(params[k], float), (n,)) for k in TOP_PARAMETERS])


@takes_top
def continuation(
    model,
    *,
    vary,
    range=None,
    L=None,
    lam=None,
    alpha,
    mu,
    rho,
    W_max=20.0,
    amplitude="paper",
    seeds_per_value=61,
    value_seeds=13,
    continuation=None,
) -> list[CurveBranch]:
    """The rolling family at fixed Jellett constant L continued in one parameter `vary` over `range`.

    vary: "lam" (at fixed L: exactly `lambda_continuation`), "alpha", "mu", "rho" (at fixed lam and L) or "L"
    (at fixed lam).  range: (min, max) of the varied parameter (default DEFAULT_RANGES).  Each CurveBranch has
    W, theta, stable on every point, `values` (the varied parameter), lam (every point) and special points: LP
    (folds in the varied parameter), BP (ends on a vertical state), HB (viscous: nutation stability changes), EP.
    Only laws without pivot torque have rolling equilibria; for Contensou friction this raises ValueError.
    """
    vary = _check_name(vary)
    lo, hi = _check_range(vary, DEFAULT_RANGES[vary] if range is None else range)
    law = get_friction_law(model)
    if law.has_pivot_torque:
        raise AnalysisError(f"model {law.name!r} has no rolling equilibria to continue (no Jellett integral)", "law")
    if vary == "lam":
        if L is None:
            raise AnalysisError("L is required when the family is continued in lam", "L")
        check_parameter("alpha", alpha), check_parameter("mu", mu), check_parameter("rho", rho)
        branches = lambda_continuation(
            law.name, L=L, lam_range=(lo, hi), alpha=alpha, mu=mu, rho=rho, W_max=W_max, amplitude=amplitude,
            seeds_per_lambda=seeds_per_value, lambda_seeds=value_seeds, continuation=continuation,
        )  # fmt: skip
        return CurveList(dataclasses.replace(br, vary="lam", values=br.lam) for br in branches)
    fixed = _fixed_values((vary,), lam, alpha, mu, rho, L)
    F, tests, others = _family_functions(law.name, vary, amplitude)
    q_scale = 0.2 * (hi - lo) / 0.9  # as lam's 0.2 over its default range 0.6 .. 1.5
    scale = (1.0, 0.2, q_scale)
    problem = ContinuationProblem(
        F,
        tests,
        parameter_index=2,
        detect_bp=True,
        bounds=([-W_max, -1.0, lo], [W_max, 1.0, hi]),
        scale=list(scale),
        parameters=[fixed[n] for n in others],
    )
    seeds = _family_seeds(vary, lo, hi, fixed, W_max, value_seeds, seeds_per_value)
    fs = free_slow_functions(law.name, amplitude=amplitude)
    nutation_known = "slip" not in law.discontinuous_at
    settings = with_step_control(LAMBDA_CONTINUATION_SETTINGS, continuation)
    branches = []
    for br in _trace_families(problem, seeds, scale, settings):
        Y = br.x
        theta = np.arccos(np.clip(Y[:, 1], -1, 1))
        values = Y[:, 2].copy()
        per_point = dict(fixed, **{vary: values})
        Z = _top_rows(Y[:, 0], theta, per_point)
        sigma = evaluate_along(fs, "sigma", Z)
        growth = evaluate_along(fs, "growth", Z) if nutation_known else np.full(len(Y), -np.inf)
        stable = stable_flags(sigma, growth)

        def where(sp):
            return dict(fixed, **{vary: float(sp.x[2])})

        branches.append(
            CurveBranch(
                kind="rolling family",
                model=law.name,
                W=Y[:, 0],
                theta=theta,
                stable=stable,
                special_points=family_special_points(br, stable, where),
                stop_reasons=br.stop_reasons,
                closed=br.closed,
                lam=np.broadcast_to(np.asarray(per_point["lam"], float), (len(Y),)),
                params=dict(fixed),
                indicators={"sigma": sigma, "growth": growth},
                vary=vary,
                values=values,
            )
        )
    return branches


# ----------------------------------------------------------------------------------------------------------
# Two-parameter continuation of the family's special points
# ----------------------------------------------------------------------------------------------------------
LOCUS_SETTINGS = LAMBDA_CONTINUATION_SETTINGS


@dataclass(frozen=True)
class LocusPoint:
    """A labelled point of a locus: both parameters, the state and Jellett's L there, and why it is special."""

    label: str
    p1: float
    p2: float
    W: float
    theta: float
    L: float
    note: str = ""


@dataclass(frozen=True, repr=False)
class ParameterLocus:
    """A curve of special points of the rolling family in the plane of two parameters `vary` = (p1, p2).

    kind: "LP", "BP0", "BPpi", "LP-BP" (note: upright or inverted) or "transition".  p1, p2, W, theta, L: every
    point, each a corrector solution (residual: the largest |F| over the points).  start: the located point the
    locus was continued from.  special_points: its folds in p2 (LP, located), its turns in p1 (TP, the nearest
    traced point), its ends (EP, with the reason in the note)."""

    kind: str
    vary: tuple[str, str]
    p1: np.ndarray
    p2: np.ndarray
    W: np.ndarray
    theta: np.ndarray
    L: np.ndarray
    special_points: tuple[LocusPoint, ...]
    stop_reasons: tuple[str, ...]
    start: LocusPoint
    residual: float
    note: str = ""
    fixed: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.p1)

    def __repr__(self) -> str:
        p1, p2 = self.vary
        labels = ", ".join(sp.label for sp in self.special_points)
        return (
            f"ParameterLocus({self.kind}{' ' + self.note if self.note else ''}, {len(self)} points, "
            f"{p1} {self.p1.min():.4g}..{self.p1.max():.4g}, {p2} {self.p2.min():.4g}..{self.p2.max():.4g}; {labels})"
        )


def _check_vary_pair(kind, vary):
    if kind not in LOCUS_KINDS:
        raise AnalysisError(f"kind must be one of {', '.join(LOCUS_KINDS)}; got {kind!r}", "kind")
    try:
        p1, p2 = vary
    except (TypeError, ValueError):
        raise AnalysisError(f"vary must be two parameter names (p1, p2); got {vary!r}", "vary") from None
    _check_name(p1), _check_name(p2)
    if p1 == p2:
        raise AnalysisError(f"vary must name two different parameters; got {vary!r}", "vary")
    if kind in ("LP-BP", "transition") and "L" in vary:
        raise AnalysisError(
            f"the {kind} locus does not depend on L (it holds for every L): vary two of lam, alpha, mu, rho", "vary"
        )
    if kind == "transition" and p1 != "lam":
        raise AnalysisError(
            "the transition locus is located in lam first (boundary_transitions): vary must be ('lam', p2)", "vary"
        )
    if kind == "LP-BP" and p1 not in ("lam", "alpha"):
        raise AnalysisError("the LP-BP point is located in p1 on the vertical state: p1 must be lam or alpha", "vary")
    return p1, p2


@functools.lru_cache(maxsize=32)
def _locus_functions(law_name, kind, vary, x_vertical, amplitude):
    """F(y, p) of a locus (module docstring) and the fixed parameters' names, in FAMILY_PARAMETERS order."""
    uses_L = kind in ("LP", "BP0", "BPpi")
    fixed_names = tuple(n for n in FAMILY_PARAMETERS if n not in vary and (uses_L or n != "L"))
    q, p, v = _symbols(vary, fixed_names)
    W, s = ca.SX.sym("W"), ca.SX.sym("s")  # s: cos Theta (LP), Theta (transition); unused on a vertical
    if kind == "transition":
        fs = free_slow_functions(law_name, amplitude=amplitude)
        z = ca.vertcat(W, s, *(v[n] for n in TOP_PARAMETERS))
        g = fs["growth_scaled"](z)
        y = ca.vertcat(W, s, q)
        F = ca.vertcat(g, ca.gradient(g, W), ca.gradient(g, s))
        return ca.Function("transition_locus", [y, p], [F]), fixed_names
    x = s if kind == "LP" else x_vertical
    rolling = rolling_residual_from_cos(W, x, v["lam"], v["alpha"])
    if kind == "LP-BP":
        eqs = [rolling, fold_expression(W, x, v["lam"], v["alpha"])]
    else:
        eqs = [rolling, jellett_from_cos(W, x, v["alpha"]) - v["L"]]
        if kind == "LP":
            eqs.append(fold_expression(W, x, v["lam"], v["alpha"]))
    y = ca.vertcat(W, s, q) if kind == "LP" else ca.vertcat(W, q)
    return ca.Function(kind.replace("-", "_") + "_locus", [y, p], [ca.vertcat(*eqs)]), fixed_names


def _vertical_lp_bp_seeds(vary, lo, hi, fixed, x_v, W_max, n=401):
    """LP-BP points at the fixed p2 on the vertical x_v: the sign changes of the fold test along the closed-form
    family's vertical point W = 1/sqrt(d) over a p1 grid, refined by CasADi's Newton rootfinder in (W, p1)."""
    p1 = vary[0]
    F, fixed_names = _locus_functions("viscous", "LP-BP", vary, x_v, "paper")
    grid = np.linspace(lo, hi, n)
    vals, Ws = [], []
    for q in grid:
        p = dict(fixed, **{p1: q})
        d = (1 - p["lam"]) * x_v + p["lam"] * p["alpha"]
        W = 1 / np.sqrt(d) if d > (1 / W_max) ** 2 else np.nan
        Ws.append(W)
        vals.append(float(fold_expression(W, x_v, p["lam"], p["alpha"])) if np.isfinite(W) else np.nan)
    vals_a = np.array(vals)
    y2 = ca.SX.sym("y2", 2)
    pv = [fixed[n] for n in fixed_names]
    z = ca.vertcat(y2, fixed[vary[1]])
    solve = ca.rootfinder("lp_bp", "newton", ca.Function("g", [y2], [F(z, pv)]), {"abstol": 1e-13})
    seeds = []
    for k in np.flatnonzero(np.isfinite(vals_a[:-1]) & np.isfinite(vals_a[1:]) & (vals_a[:-1] * vals_a[1:] < 0)):
        t = vals_a[k] / (vals_a[k] - vals_a[k + 1])
        guess = [Ws[k] + t * (Ws[k + 1] - Ws[k]), grid[k] + t * (grid[k + 1] - grid[k])]
        try:
            W, q = (float(c) for c in np.asarray(solve(guess)).ravel())
        except RuntimeError:
            continue
        seeds.append(np.array([W, q, fixed[vary[1]]]))
    return seeds


@takes_top
def locus(
    model,
    kind,
    *,
    vary,
    ranges=None,
    L=None,
    lam=None,
    alpha,
    mu,
    rho,
    W_max=20.0,
    amplitude="paper",
    continuation=None,
) -> list[ParameterLocus]:
    """The loci of one kind of special point of the rolling family in the plane vary = (p1, p2) (module docstring).

    The start: the special points located at p2 = its keyword value (lam, alpha, ... or L), over p1's range;
    each is continued in (p1, p2) within `ranges` = ((p1_min, p1_max), (p2_min, p2_max)) (default DEFAULT_RANGES).
    LP-BP and transition need no L.  Only laws without pivot torque have a rolling family (ValueError otherwise;
    "transition" concerns the nutation boundaries and works for every law)."""
    p1, p2 = _check_vary_pair(kind, vary)
    ranges = ranges if ranges is not None else (DEFAULT_RANGES[p1], DEFAULT_RANGES[p2])
    (lo1, hi1), (lo2, hi2) = _check_range(p1, ranges[0]), _check_range(p2, ranges[1])
    law = get_friction_law(model)
    if law.has_pivot_torque and kind != "transition":
        raise AnalysisError(
            f"model {law.name!r} has no rolling family, so no {kind} locus (no Jellett integral)", "law"
        )
    uses_L = kind in ("LP", "BP0", "BPpi")
    start_values = _fixed_values((p1,), lam, alpha, mu, rho, L, needs_L=uses_L)
    if not lo2 <= start_values[p2] <= hi2:
        raise AnalysisError(
            f"{p2} = {start_values[p2]:g} (where the locus starts) lies outside its range {ranges[1]!r}", p2
        )
    fixed = {k: v for k, v in start_values.items() if k not in vary}
    settings = with_step_control(LOCUS_SETTINGS, continuation)
    scale = {"W": 1.0, "x": 0.2, p1: 0.2 * (hi1 - lo1) / 0.9, p2: 0.2 * (hi2 - lo2) / 0.9}
    out: list[ParameterLocus] = []
    verticals = {"BP0": (1.0,), "BPpi": (-1.0,), "LP-BP": (1.0, -1.0)}.get(kind, (None,))
    for x_v in verticals:
        F, fixed_names = _locus_functions(law.name, kind, (p1, p2), x_v, amplitude)
        seeds = _locus_start(law.name, kind, (p1, p2), (lo1, hi1), start_values, x_v, W_max, amplitude)
        with_state = kind in ("LP", "transition")
        sc = [scale["W"]] + ([0.2] if with_state else []) + [scale[p1], scale[p2]]
        lower = [-W_max] + ([-1.0 if kind == "LP" else 0.0] if with_state else []) + [lo1, lo2]
        upper = [W_max] + ([1.0 if kind == "LP" else np.pi] if with_state else []) + [hi1, hi2]
        problem = ContinuationProblem(
            F,
            None,
            parameter_index=len(sc) - 1,
            detect_bp=False,
            bounds=(lower, upper),
            scale=sc,
            parameters=[fixed[n] for n in fixed_names],
        )
        for br, start in _trace_loci(problem, seeds, sc, settings):
            out.append(_as_locus(kind, (p1, p2), br, start, x_v, fixed, problem))
    return out


def _locus_start(law_name, kind, vary, range1, start_values, x_v, W_max, amplitude):
    """The located special points at p2's start value, as points y of the locus system (starting the locus)."""
    p1, p2 = vary
    q2 = start_values[p2]
    if kind == "LP-BP":
        lo1, hi1 = range1
        return _vertical_lp_bp_seeds(vary, lo1, hi1, start_values, x_v, W_max)
    if kind == "transition":
        from tippe_bif.analysis.transitions import boundary_transitions  # the nutation boundaries' own locator

        top = {k: start_values[k] for k in ("alpha", "mu", "rho")}
        found = boundary_transitions(law_name, lam_range=range1, amplitude=amplitude, **top)
        return [np.array([t.W, t.theta, t.lam, q2]) for t in found]
    kw = {k: v for k, v in start_values.items() if k != p1}
    branches = continuation(law_name, vary=p1, range=range1, W_max=W_max, amplitude=amplitude, **kw)
    seeds = []
    for b in branches:
        for sp in b.special_points:
            q1 = float(b.values[sp.index]) if b.values is not None else np.nan
            if kind == "LP" and sp.label == "LP":
                seeds.append(np.array([sp.W, np.cos(sp.theta), q1, q2]))
            elif kind in ("BP0", "BPpi") and sp.label == "BP" and (sp.theta < 1) == (kind == "BP0"):
                seeds.append(np.array([sp.W, q1, q2]))
    return seeds


def _trace_loci(problem, seeds, scale, settings, cover=0.05):
    """(locus branch, the located point it started from) for each point not on a locus already traced."""
    hold = len(seeds[0]) - 1 if seeds else None
    near = functools.partial(_near, scale=scale)
    yield from trace_from_seeds(problem, seeds, settings, near=near, cover=cover, traced=[], hold=hold)


def _as_locus(kind, vary, br, start, x_v, fixed, problem) -> ParameterLocus:
    p1, p2 = vary
    Y = br.x
    if kind == "LP":
        W, x, q1, q2 = Y.T
        theta = np.arccos(np.clip(x, -1, 1))
    elif kind == "transition":
        W, theta, q1, q2 = Y.T
        x = np.cos(theta)
    else:
        W, q1, q2 = Y.T
        x = np.full(len(Y), x_v)
        theta = np.arccos(x)
    values = {n: np.full(len(Y), v) for n, v in fixed.items()} | {p1: q1, p2: q2}
    alpha_v = values["alpha"]
    L = values["L"] if "L" in values else jellett_from_cos(W, x, alpha_v)
    residual = max(problem.residual(row) for row in Y)
    if residual > CONVERGED:
        raise AnalysisError(f"{kind} locus: a point has residual {residual:.2e} > {CONVERGED:g}")

    def point(label, i, note=""):
        return LocusPoint(label, float(q1[i]), float(q2[i]), float(W[i]), float(theta[i]), float(L[i]), note)

    specials = []
    ends = iter(br.stop_reasons)
    for sp in br.special_points:
        i = int(sp.index)
        if sp.label == "LP":
            specials.append(point("LP", i, f"the locus folds in {p2}"))
        elif sp.label == "EP":
            reason = next(ends, "")
            if kind == "LP" and abs(abs(x[i]) - 1) < 1e-12:
                where = "upright" if x[i] > 0 else "inverted"
                specials.append(point("LP-BP", i, f"ends on the {where} state: the fold is born there"))
            elif abs(abs(W[i]) - problem.upper[0]) < 1e-9:
                specials.append(point("EP", i, f"{reason}: |W| reaches W_max (the family's W -> infinity)"))
            else:
                specials.append(point("EP", i, reason))
    t1 = br.tangent[:, len(Y[0]) - 2]
    for k in np.flatnonzero(np.sign(t1[:-1]) * np.sign(t1[1:]) < 0):
        specials.append(point("TP", int(k), f"the locus turns back in {p1} (nearest traced point)"))
    start_pt = int(np.argmin(np.linalg.norm(Y - start, axis=1)))
    note = "" if x_v is None or kind not in ("LP-BP",) else ("upright" if x_v > 0 else "inverted")
    return ParameterLocus(
        kind, (p1, p2), q1.copy(), q2.copy(), W.copy(), theta.copy(), np.asarray(L, float).copy(),
        tuple(specials), tuple(br.stop_reasons), point("start", start_pt, "the located point the locus starts from"),
        float(residual), note, dict(fixed),
    )  # fmt: skip


FAR_W = 1e6  # "W -> infinity": rolling(W, x)/W = (x - 1/W^2)/lam - (x - alpha), its 1/W^2 term below rounding


def group_boundaries(
    *,
    vary,
    ranges=None,
    lam=None,
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    n_seeds=5,
    continuation=None,
) -> list[ParameterLocus]:
    """Where the rolling family meets a vertical state at W -> infinity, i.e. where L_upright or L_inverted runs
    to infinity and a vertical state's stability stops depending on the spin: the borders of Ueda's groups.

    The BP0 / BPpi loci at L = infinity, continued in vary = (p1, p2) (two of lam, alpha, mu, rho) on
    F = rolling(FAR_W, +-1; lam, alpha) / FAR_W, seeded by the sign changes of F along p1 at n_seeds values of p2.
    (The closed forms, used only in tests: lam = 1/(1 - alpha) upright, lam = 1/(1 + alpha) inverted.)  Neither
    lam nor alpha varied: the groups do not change in the plane, no boundary."""
    p1, p2 = vary
    for name in vary:
        if name not in TOP_PARAMETERS:
            raise AnalysisError(
                f"group boundaries lie in the plane of two of {', '.join(TOP_PARAMETERS)}; got {vary!r}", "vary"
            )
    ranges = ranges if ranges is not None else (DEFAULT_RANGES[p1], DEFAULT_RANGES[p2])
    (lo1, hi1), (lo2, hi2) = _check_range(p1, ranges[0]), _check_range(p2, ranges[1])
    if "lam" not in vary and "alpha" not in vary:
        return []
    fixed = {k: v for k, v in _fixed_values(vary, lam, alpha, mu, rho, None, needs_L=False).items() if k not in vary}
    settings = with_step_control(LOCUS_SETTINGS, continuation)
    sc = [0.2 * (hi1 - lo1) / 0.9, 0.2 * (hi2 - lo2) / 0.9]
    out = []
    for x_v, kind in ((1.0, "BP0"), (-1.0, "BPpi")):
        q, p, v = _symbols(vary, tuple(fixed))
        F = ca.Function("far_" + kind, [q, p], [rolling_residual_from_cos(FAR_W, x_v, v["lam"], v["alpha"]) / FAR_W])
        pv = [fixed[n] for n in fixed]
        problem = ContinuationProblem(
            F, None, parameter_index=1, detect_bp=False, bounds=([lo1, lo2], [hi1, hi2]), scale=sc, parameters=pv
        )
        seeds = []
        for axis, (lo, hi), (lo_o, hi_o) in ((0, (lo1, hi1), (lo2, hi2)), (1, (lo2, hi2), (lo1, hi1))):
            grid = np.linspace(lo, hi, 201)  # scanned along each axis: F may depend on one of them only
            for other in np.linspace(lo_o, hi_o, n_seeds):
                pts = [[g, other] if axis == 0 else [other, g] for g in grid]
                vals = np.array([float(F(pt, pv)) for pt in pts])
                for k in np.flatnonzero(vals[:-1] * vals[1:] < 0):
                    t = vals[k] / (vals[k] - vals[k + 1])
                    seeds.append(np.asarray(pts[k]) + t * (np.asarray(pts[k + 1]) - np.asarray(pts[k])))
        for br, start in _trace_loci(problem, seeds, [1.0] + sc[1:], settings):
            Y = br.x
            n = len(Y)
            residual = max(problem.residual(row) for row in Y)
            theta = 0.0 if x_v > 0 else float(np.pi)

            def point(label, i, note="", Y=Y, theta=theta):
                return LocusPoint(label, float(Y[i, 0]), float(Y[i, 1]), FAR_W, theta, float("inf"), note)

            ends = iter(br.stop_reasons)
            specials = tuple(
                point(sp.label, int(sp.index), next(ends, "") if sp.label == "EP" else f"folds in {p2}")
                for sp in br.special_points
            )
            state = "upright" if x_v > 0 else "inverted"
            out.append(
                ParameterLocus(
                    kind,
                    (p1, p2),
                    Y[:, 0].copy(),
                    Y[:, 1].copy(),
                    np.full(n, FAR_W),
                    np.full(n, theta),
                    np.full(n, np.inf),
                    specials,
                    tuple(br.stop_reasons),
                    point("start", int(np.argmin(np.linalg.norm(Y - start, axis=1)))),
                    float(residual),
                    f"L -> infinity: {state} spinning's stability stops depending on the spin",
                    dict(fixed),
                )  # fmt: skip
            )
    return out
