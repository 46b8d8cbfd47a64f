"""The curves of the averaged system: equilibria, nutation boundaries, lam-continuation and the (lam, L) chart.

Built on the generic continuation core (tippe_bif.numerics) with the slow functions of
`slow_functions`.  What each curve is:

* equilibria (viscous, dry): the rolling precessions U = 0.  Stability on every point from the transverse
  index sigma (eigenvalue of the (W, Theta) flow across the curve; for dry friction, Filippov attractivity
  of the sliding set) and, for viscous friction, the sign of the nutation growth rate.  Special points:
  LP where sigma changes sign (fold of the rolling family at fixed Jellett constant L), HB where the
  nutation growth rate changes sign, EP at branch ends.  For dry friction the first-order nutation rate
  diverges to -infinity as U -> 0 (the seed's Xi1/|U| with Xi1 < 0); that expansion needs c omega0 << |U|
  and is not uniform as U -> 0, so `stable` on the dry sliding set is its attractivity in the averaged
  (W, Theta) flow alone (the full model sticks instead: see docs/theory.md).
* Contensou: the slow flow has no equilibria in the plane (docs/theory.md), so `equilibrium_branches`
  returns no branch; `organising_curves` traces what organises that flow instead: the no-slip curve U = 0
  and the nullclines dW/dtau = 0 and dTheta/dtau = 0.
* nutation boundaries: every component of {(1/a) da/dtau = 0} in the window, traced on the rate times a
  positive factor that removes its poles (see `slow_functions`).  `stable` on a boundary point
  says that the slow flow there carries the state into the region where the nutation decays.  Special
  points: HB where a boundary crosses the equilibrium curve (UZ where it crosses the no-slip curve of a law
  with pivot torque), BP where two boundary components cross, EP at ends.
* lam-continuation at fixed L: the rolling family (rolling = 0, L = L0) in (W, Theta, lam).  Theta = 0 and
  Theta = pi are the vertical states: the family ends there on a BP (it meets the branch of vertical
  spinning states); folds in lam are LP; nutation stability changes HB.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from tippe_bif.analysis.slow_functions import SlowFunctions, slow_functions, vertical_chart_functions
from tippe_bif.display import ChartDisplay, CurveDisplay, CurveList, LocusDisplay
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.averaged import VERTICAL_GUARD  # |sin Theta| below which rates are rounding noise
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import DEFAULT_WINDOW, TopParameters, takes_top
from tippe_bif.numerics import (
    DEFAULT_CURVE_SETTINGS,
    ContinuationProblem,
    ContinuationSettings,
    continue_branch,
    find_curve_components,
)

DEFAULT_GRID = (81, 81)


@dataclass
class CurvePoint:
    """A labelled point: AUTO label, position, the test-function value there, and a note."""

    label: str
    W: float
    theta: float
    test_value: float = 0.0
    note: str = ""
    lam: float | None = None
    L: float | None = None
    index: int = -1  # position on its branch's arrays
    stability_change: str = ""  # "stable -> unstable", "unstable -> stable" or "" (along increasing index)
    parameters: dict = field(default_factory=dict)  # every parameter there (continuation in any parameter)


def _span(values) -> str:
    a = np.asarray(values, dtype=float)
    return f"{a.min():.4g}..{a.max():.4g}" if a.size and np.isfinite(a).any() else "-"


@dataclass(repr=False)
class CurveBranch(CurveDisplay):
    """One traced curve of the slow plane (or of the lam-continuation) with per-point stability."""

    kind: str
    model: str
    W: np.ndarray
    theta: np.ndarray
    stable: np.ndarray
    special_points: list
    stop_reasons: list
    closed: bool = False
    lam: np.ndarray | None = None
    params: dict = field(default_factory=dict)
    indicators: dict = field(default_factory=dict)  # per-point sigma, growth, ... used for `stable`
    vary: str = ""  # the continued parameter ("lam", "alpha", "mu", "rho" or "L"), if any
    values: np.ndarray | None = None  # its value on every point

    def __len__(self):
        return len(self.W)

    def __repr__(self) -> str:  # a notebook cell shows the curve's summary, not its arrays
        lam = f", lam {_span(self.lam)}" if self.lam is not None else ""
        labels = ", ".join(sp.label for sp in self.special_points)
        return (
            f"CurveBranch({self.kind!r}, {self.model!r}, {len(self)} points, W {_span(self.W)}, theta "
            f"{_span(self.theta)}{lam}, {int(np.sum(self.stable))} stable, special [{labels}], "
            f"stops {[str(r) for r in self.stop_reasons]}{', closed' if self.closed else ''})"
        )


def _window(window):
    w = tuple(float(v) for v in (window if window is not None else DEFAULT_WINDOW))
    if len(w) != 4 or not (w[0] < w[1] and w[2] < w[3]):
        raise ValueError(f"window must be (W_min, W_max, theta_min, theta_max) with min < max; got {window!r}")
    if w[2] < 0 or w[3] > np.pi:
        raise ValueError(f"window theta range must lie in [0, pi]; got {w[2]:g} .. {w[3]:g}")
    return w


def _top(lam, alpha, mu, rho):
    top = TopParameters(lam, alpha, mu, rho)
    return top, {"lam": top.lam, "alpha": top.alpha, "mu": top.mu, "rho": top.rho}


def _evaluate(sf, name, X):
    """A slow function along a curve (rows of X = (W, Theta[, lam])); NaN within VERTICAL_GUARD of the vertical."""
    fn = sf[name].map(len(X))
    with np.errstate(all="ignore"):
        vals = np.array(fn(X.T)).ravel()
    if name in ("sigma", "growth"):
        vals = np.where(np.abs(np.sin(X[:, 1])) < VERTICAL_GUARD, np.nan, vals)
    return vals


def _stable_flags(sigma, growth):
    """sigma < 0 and growth < 0 per point; where either is undefined (NaN: at the vertical states) the flag is
    the limit along the branch, i.e. that of the nearest point where both are defined.

    A value within rounding of zero (|v| <= 1e-12 max(1, max |v| on the branch)) counts as zero, so not stable:
    at a located LP or HB the indicator is zero to ~1e-16 with either sign, and the flag there would otherwise
    depend on that rounding (and differ between the mirror branches W -> -W)."""
    sigma, growth = _snap_to_zero(sigma), _snap_to_zero(growth)
    defined = ~np.isnan(sigma) & ~np.isnan(growth)
    flags = (sigma < 0) & (growth < 0)
    if defined.all() or not defined.any():
        return flags
    idx = np.flatnonzero(defined)
    nearest = idx[np.clip(np.searchsorted(idx, np.arange(len(flags))), 0, len(idx) - 1)]
    left = idx[np.clip(np.searchsorted(idx, np.arange(len(flags))) - 1, 0, len(idx) - 1)]
    pick = np.where(np.abs(left - np.arange(len(flags))) < np.abs(nearest - np.arange(len(flags))), left, nearest)
    return np.where(defined, flags, flags[pick])


def _snap_to_zero(values):
    values = np.asarray(values, dtype=float)
    finite = np.isfinite(values)
    if not finite.any():
        return values
    floor = 1e-12 * max(1.0, float(np.max(np.abs(values[finite]))))
    return np.where(np.abs(values) <= floor, 0.0, values)


def _stability_change(stable, index) -> str:
    """How the branch's stable flag changes across a special point (it sits at `index` of the arrays)."""
    if stable is None or index <= 0 or index >= len(stable) - 1:
        return ""
    before, after = bool(stable[index - 1]), bool(stable[index + 1])
    if before == after:
        return ""
    return "stable -> unstable" if before else "unstable -> stable"


def _relabel(core_branch, rename, lam_index=None, stable=None):
    pts = []
    for sp in core_branch.special_points:
        label = rename.get(sp.label, sp.label)
        change = _stability_change(stable, sp.index)
        note = "; ".join(v for v in (sp.note, change) if v)
        pts.append(
            CurvePoint(
                label,
                float(sp.x[0]),
                float(sp.x[1]),
                float(sp.test_value),
                note,
                lam=float(sp.x[lam_index]) if lam_index is not None else None,
                index=int(sp.index),
                stability_change=change,
            )
        )
    return pts


@takes_top
@honour_interrupts()
def equilibrium_branches(
    model, *, lam, alpha, mu, rho, window=None, grid=DEFAULT_GRID, amplitude="paper", continuation=None
) -> list[CurveBranch]:
    """Regular-precession equilibria of the averaged (W, Theta) flow in the window, with stability.

    window = (W_min, W_max, theta_min, theta_max), default (-5, 5, 0.05, pi - 0.05).  No window shows a whole
    rolling curve: W^2 = 1/((1 - lam) cos Theta + lam alpha) runs to infinity where the denominator vanishes (for
    lam = 1.5 at Theta = 0.93); a branch cut by the window ends with the stop reason "left the window".  For viscous and dry
    friction these are the rolling precessions; for Contensou friction there are none (an empty list: see
    `organising_curves`).  Each branch has arrays W, theta, stable, special points (LP, HB, EP) and stop
    reasons for both ends.
    """
    law = get_friction_law(model)
    w = _window(window)
    top, params = _top(lam, alpha, mu, rho)
    if law.has_pivot_torque:
        return CurveList()
    sf = slow_functions(law.name, lam=None, alpha=top.alpha, mu=top.mu, rho=top.rho, amplitude=amplitude)
    nutation_known = "slip" not in law.discontinuous_at
    tests = {"FOLD_L": sf["fold"]}
    if nutation_known:
        tests["HB"] = sf["growth"]
    raw = find_curve_components(
        sf["rolling"],
        w,
        grid,
        params=[top.lam],
        settings=with_step_control(DEFAULT_CURVE_SETTINGS, continuation),
        test_functions=tests,
        parameter_index=None,
        detect_bp=True,
    )
    out = []
    for br in raw:
        X = br.x
        XL = _with_lam(X, top.lam)
        sigma = _evaluate(sf, "sigma", XL)
        growth = _evaluate(sf, "growth", XL) if nutation_known else np.full(len(X), -np.inf)
        stable = _stable_flags(sigma, growth)
        out.append(
            CurveBranch(
                "equilibria",
                law.name,
                X[:, 0].copy(),
                X[:, 1].copy(),
                stable,
                _relabel(br, {"FOLD_L": "LP"}, stable=stable),
                list(br.stop_reasons),
                br.closed,
                None,
                params,
                {"sigma": sigma, "growth": growth},
            )
        )
    return CurveList(out)


@takes_top
@honour_interrupts()
def nutation_boundaries(
    model, *, lam, alpha, mu, rho, window=None, grid=DEFAULT_GRID, amplitude="paper", continuation=None
) -> list[CurveBranch]:
    """Every component of the curve (1/a) da/dtau = 0 in the window (the borders of the regions where the
    nutation amplitude a grows), for the amplitude measure `amplitude` ("paper", "theta", "energy", "action").
    """
    law = get_friction_law(model)
    w = _window(window)
    top, params = _top(lam, alpha, mu, rho)
    plane = _plane_functions(law.name, top.alpha, top.mu, top.rho, amplitude)
    crossing_label = "UZ" if law.has_pivot_torque else "HB"
    raw = find_curve_components(
        plane.sf["growth_scaled"],
        w,
        grid,
        params=[top.lam],
        settings=with_step_control(DEFAULT_CURVE_SETTINGS, continuation),
        test_functions={crossing_label: plane.slip_times_W},
        parameter_index=None,
        detect_bp=True,
    )
    out = []
    for br in raw:
        X = br.x
        XL = _with_lam(X, top.lam)
        flux = np.array(plane.into_decay.map(len(X))(XL.T)).ravel()
        out.append(
            CurveBranch(
                "nutation boundary",
                law.name,
                X[:, 0].copy(),
                X[:, 1].copy(),
                flux < 0,
                _relabel(br, {}),
                list(br.stop_reasons),
                br.closed,
                None,
                params,
                {"flux": flux},
            )
        )
    return CurveList(out)


def _with_lam(X, lam):
    """Rows (W, Theta) with lam appended: the arguments of the slow functions of free lam."""
    return np.column_stack([X, np.full(len(X), float(lam))])


@dataclass(frozen=True)
class _PlaneFunctions:
    """The slow functions of free lam (z = (W, Theta, lam)) and those derived from them for the plane curves."""

    sf: SlowFunctions
    slip_times_W: ca.Function  # U W: vanishes with U but, unlike U, does not change sign through U's pole at W = 0
    into_decay: ca.Function  # grad(growth) . (dW, dTheta): < 0 where the flow enters the region of decay
    towards_less_slip: ca.Function  # grad(U) . (dW, dTheta): < 0 where the flow crosses towards decreasing U


@functools.lru_cache(maxsize=32)
def _plane_functions(law_name, alpha, mu, rho, amplitude) -> _PlaneFunctions:
    """Built once per law and top, for every lam: the plane curves at different lam then share the continuation
    core's kernels (lam is the curves' parameter input)."""
    sf = slow_functions(law_name, lam=None, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
    z = ca.SX.sym("z", 3)
    flow = ca.vertcat(sf["dW"](z), sf["dtheta"](z))

    def flux(name):
        return ca.dot(ca.gradient(sf[name](z), z)[:2], flow)

    return _PlaneFunctions(
        sf,
        ca.Function("UW", [z], [sf["U"](z) * z[0]]),
        ca.Function("into_decay", [z], [flux("growth")]),
        ca.Function("towards_less_slip", [z], [flux("U")]),
    )


def _crossing_towards_smaller_slip(plane, XL):
    """grad(U) . (dW, dTheta) < 0 along the curve (rows W, Theta, lam): the slow flow crosses it towards
    decreasing U."""
    return np.array(plane.towards_less_slip.map(len(XL))(XL.T)).ravel() < 0


@takes_top
@honour_interrupts()
def organising_curves(model, *, lam, alpha, mu, rho, window=None, grid=DEFAULT_GRID, continuation=None):
    """The no-slip curve U = 0 and the nullclines dW/dtau = 0, dTheta/dtau = 0 of the slow flow.

    For Contensou friction these organise the phase portrait in place of equilibria; `stable` is True where
    the flow crosses the curve towards decreasing U (no special meaning for the nullclines: all False).
    """
    law = get_friction_law(model)
    w = _window(window)
    top, params = _top(lam, alpha, mu, rho)
    plane = _plane_functions(law.name, top.alpha, top.mu, top.rho, "paper")
    out = []
    for kind, name in (("no-slip curve", "rolling"), ("nullcline dW=0", "dW"), ("nullcline dTheta=0", "dtheta")):
        settings = with_step_control(DEFAULT_CURVE_SETTINGS, continuation)
        curves = find_curve_components(plane.sf[name], w, grid, params=[top.lam], settings=settings, detect_bp=False)
        for br in curves:
            X = br.x
            flags = (
                _crossing_towards_smaller_slip(plane, _with_lam(X, top.lam))
                if name == "rolling"
                else np.zeros(len(X), bool)
            )
            out.append(
                CurveBranch(
                    kind,
                    law.name,
                    X[:, 0].copy(),
                    X[:, 1].copy(),
                    flags,
                    _relabel(br, {}),
                    list(br.stop_reasons),
                    br.closed,
                    None,
                    params,
                )
            )
    return CurveList(out)


LAMBDA_CONTINUATION_SETTINGS = ContinuationSettings(initial_step=0.01, max_step=0.05, min_step=1e-9, max_points=5000)

STEP_CONTROL_KEYS = ("initial_step", "min_step", "max_step", "max_points")


def with_step_control(base: ContinuationSettings, continuation: Mapping[str, float] | None) -> ContinuationSettings:
    """`base` with the caller's step control: `continuation` maps any of STEP_CONTROL_KEYS to a value (steps in
    the continuation's scaled arclength: grid cells for curves in the (W, Theta) window, the scaled (W, cos Theta,
    lam) for lam-continuation); None or {} keeps the adaptive defaults."""
    if not continuation:
        return base
    unknown = sorted(set(continuation) - set(STEP_CONTROL_KEYS))
    if unknown:
        raise ValueError(f"continuation: unknown key(s) {unknown}; allowed: {', '.join(STEP_CONTROL_KEYS)}")
    values: dict = {k: (int(v) if k == "max_points" else float(v)) for k, v in continuation.items()}
    return dataclasses.replace(base, **values)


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
        raise ValueError(f"model {law.name!r} has no rolling equilibria to continue (no Jellett integral)")
    lo, hi = _lam_range(lam_range, alpha, mu, rho)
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
    for br in _trace_new_branches(problem, seeds, [], settings=settings):
        Y = br.x
        X = np.column_stack([Y[:, 0], np.arccos(np.clip(Y[:, 1], -1, 1)), Y[:, 2]])
        sigma = _evaluate(sf, "sigma", X)
        growth_vals = _evaluate(sf, "growth", X) if nutation_known else np.full(len(X), -np.inf)
        stable = _stable_flags(sigma, growth_vals)
        pts = family_special_points(br, stable, lambda sp: {"lam": float(sp.x[2]), "L": float(L)})
        branches.append(
            CurveBranch(
                "rolling family",
                law.name,
                X[:, 0].copy(),
                X[:, 1].copy(),
                stable,
                pts,
                list(br.stop_reasons),
                br.closed,
                X[:, 2].copy(),
                params,
                {"sigma": sigma, "growth": growth_vals},
            )
        )
    return CurveList(branches)


def family_special_points(br, stable, where) -> list[CurvePoint]:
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
        change = _stability_change(stable, sp.index)
        at = where(sp)
        pts.append(
            CurvePoint(
                label,
                float(sp.x[0]),
                float(np.arccos(np.clip(x_cos, -1, 1))),
                float(sp.test_value),
                "; ".join(v for v in (note, change) if v),
                lam=at.get("lam"),
                L=at.get("L"),
                index=int(sp.index),
                stability_change=change,
                parameters={k: v for k, v in at.items() if k not in ("lam", "L")},
            )
        )
    return pts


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


def trace_from_seeds(problem, seeds, settings, *, near, cover, traced, hold=None, correct_first=False):
    """Trace each seed not already within `cover` of a branch in `traced` (which grows in place); yields
    (branch, the seed it started from).

    near(Y, seed): the seed's distance from the points Y of a traced branch, in the caller's scaling.
    hold: a coordinate kept fixed while the seed is corrected onto the curve (see `continue_branch`).
    correct_first: correct the seed onto the curve by one step and test it again before tracing (seeds that are
    interpolated, and so lie off the curve by more than a step)."""
    one_step = settings.replace(max_points=1) if correct_first else None
    for seed in seeds:
        if any(near(Y, seed) < cover for Y in traced):
            continue
        try:
            if one_step is not None:
                seed = continue_branch(problem, seed, one_step, hold=hold).x[0]
                if any(near(Y, seed) < cover for Y in traced):
                    continue
            br = continue_branch(problem, seed, settings, both_directions=True, hold=hold)
        except ValueError:
            continue  # the seed could not be corrected onto the curve: nothing to trace from it
        if len(br) < 2:
            continue
        traced.append(br.x)
        yield br, seed


def _trace_new_branches(
    problem, seeds, traced, scale=(1.0, 0.2, 0.2), cover=0.05, hold=None, settings=LAMBDA_CONTINUATION_SETTINGS
):
    """Trace each seed not already within `cover` (scaled by `scale`) of a branch in `traced`; `traced` grows."""
    div = np.asarray(scale)

    def near(Y, seed):
        return np.min(np.linalg.norm((Y - seed) / div, axis=1))

    for br, _ in trace_from_seeds(problem, seeds, settings, near=near, cover=cover, traced=traced, hold=hold):
        yield br


def _lam_range(lam_range, alpha, mu, rho):
    lo, hi = (float(v) for v in lam_range)
    if not (0 < lo < hi <= 2):
        raise ValueError(f"lam_range must satisfy 0 < min < max <= 2; got {lam_range!r}")
    TopParameters(lo, alpha, mu, rho), TopParameters(hi, alpha, mu, rho)
    return lo, hi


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


@dataclass(repr=False)
class Locus(LocusDisplay):
    """A curve of special points in the (lam, L) plane, with the (W, Theta) it passes through."""

    label: str
    lam: np.ndarray
    L: np.ndarray
    W: np.ndarray
    theta: np.ndarray
    stop_reasons: list
    note: str = ""

    def __repr__(self) -> str:
        note = f", {self.note!r}" if self.note else ""
        return f"Locus({self.label!r}, {len(self.lam)} points, lam {_span(self.lam)}, L {_span(self.L)}{note})"


@takes_top
@honour_interrupts()
def stability_chart(
    model,
    *,
    lam_range=(0.6, 1.5),
    alpha,
    mu,
    rho,
    W_max=20.0,
    amplitude="paper",
    lambda_seeds=19,
    continuation=None,
):
    """Two-parameter continuation of the rolling family's special points in the (lam, L) plane.

    Loci: "BP0" where the family meets upright spinning (Theta = 0), "BPpi" where it meets inverted spinning
    (Theta = pi), "LP" folds of the family (sigma = 0), "HB" changes of nutation stability (viscous only).
    Returns a `StabilityChart` (unpacks as ``loci, points``): points are the codimension-2 ends of LP/HB loci on a
    BP locus, labelled "LP-BP" / "HB-BP", as CurvePoint objects with lam and L set.  A law with a pivot torque
    (Contensou) has no rolling family and no Jellett integral: both lists are empty and `note` says why (its
    vertical states still have spin thresholds: `vertical_thresholds`), as in the study's chart, which then
    shows the thresholds only.
    """
    law = get_friction_law(model)
    lo, hi = _lam_range(lam_range, alpha, mu, rho)
    settings = with_step_control(LAMBDA_CONTINUATION_SETTINGS, continuation)
    chart_params = {"alpha": alpha, "mu": mu, "rho": rho, "amplitude": amplitude, "lam_range": (lo, hi)}
    if law.has_pivot_torque:  # no rolling family, so no loci (the study's chart then shows the vertical thresholds)
        return StabilityChart(law.name, [], [], NO_CHART_NOTE.format(law=law.name), chart_params)
    sf = slow_functions(law.name, lam=None, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
    loci = []
    # BP loci: rolling(W, Theta_v, lam) = 0 in (W, lam) at Theta_v = 0 and pi
    for label, theta_v in (("BP0", 0.0), ("BPpi", np.pi)):
        y = ca.SX.sym("y", 2)
        z = ca.vertcat(y[0], theta_v, y[1])
        F = ca.Function("F", [y], [sf["rolling"](z)])
        problem = ContinuationProblem(
            F, None, parameter_index=1, detect_bp=False, bounds=([-W_max, lo], [W_max, hi]), scale=[1.0, 0.2]
        )
        for sign in (1.0, -1.0):
            seed = _vertical_seed(sf, theta_v, sign, lo, hi, alpha, W_max)
            if seed is None:
                continue
            br = continue_branch(problem, seed, settings, both_directions=True)
            Z = np.column_stack([br.x[:, 0], np.full(len(br), theta_v), br.x[:, 1]])
            loci.append(
                Locus(
                    label,
                    Z[:, 2].copy(),
                    _evaluate(sf, "L", Z),
                    Z[:, 0].copy(),
                    Z[:, 1].copy(),
                    list(br.stop_reasons),
                    f"W {'>' if sign > 0 else '<'} 0",
                )
            )
    # LP locus: (rolling, fold) = 0 in (W, cos Theta, lam); HB locus: (rolling, growth) = 0 in (W, Theta, lam)
    vc = vertical_chart_functions(alpha)
    y = ca.SX.sym("y", 3)
    kinds = [("LP", ca.Function("F", [y], [ca.vertcat(vc["rolling"](y), vc["fold"](y))]), True)]
    if "slip" not in law.discontinuous_at:
        kinds.append(("HB", ca.Function("F", [y], [ca.vertcat(sf["rolling"](y), sf["growth"](y))]), False))
    points = []
    for label, F, in_cos in kinds:
        lower = [-W_max, -1.0 if in_cos else 0.0, lo]
        upper = [W_max, 1.0 if in_cos else np.pi, hi]
        problem = ContinuationProblem(
            F, None, parameter_index=2, detect_bp=False, bounds=(lower, upper), scale=[1.0, 0.2, 0.2]
        )
        traced: list = []
        seeds = _locus_seeds(vc["fold"] if in_cos else sf["growth"], in_cos, lo, hi, lambda_seeds, alpha, W_max)
        for br in _trace_new_branches(problem, seeds, traced, hold=2, settings=settings):
            Y = br.x
            theta = np.arccos(np.clip(Y[:, 1], -1, 1)) if in_cos else Y[:, 1]
            X = np.column_stack([Y[:, 0], theta, Y[:, 2]])
            locus = Locus(
                label,
                X[:, 2].copy(),
                _evaluate(sf, "L", X),
                X[:, 0].copy(),
                theta.copy(),
                list(br.stop_reasons),
            )
            loci.append(locus)
            for end in (0, -1):
                vertical = in_cos and abs(abs(Y[end, 1]) - 1) < 1e-12
                if vertical:
                    where = "upright" if Y[end, 1] > 0 else "inverted"
                    points.append(
                        CurvePoint(
                            f"{label}-BP",
                            float(X[end, 0]),
                            float(theta[end]),
                            0.0,
                            f"codimension 2: the {label} locus ends on the {where} BP locus",
                            lam=float(X[end, 2]),
                            L=float(locus.L[end]),
                        )
                    )
    note = "" if loci else f"no special points of the rolling family for lam in [{lo:g}, {hi:g}]"
    return StabilityChart(law.name, loci, points, note, chart_params)


NO_CHART_NOTE = (
    "{law} friction has a pivot torque: no Jellett integral and no rolling family, so no loci in the (lam, L) "
    "plane; its vertical states still have spin thresholds (vertical_thresholds)"
)


@dataclass(frozen=True, repr=False)
class StabilityChart(ChartDisplay):
    """The result of `stability_chart`: the loci and the codimension-2 points; unpacks as ``loci, points``.

    law: the friction law; note: why the chart is empty ("" when it is not); params: the top and the lam range
    it was computed for (for its table and drawing, `tippe_bif.display.ChartDisplay`).
    """

    law: str
    loci: list[Locus]
    points: list[CurvePoint]
    note: str = ""
    params: dict[str, Any] = field(default_factory=dict)

    def __iter__(self):  # loci, points = stability_chart(...), as when it returned that tuple
        return iter((self.loci, self.points))

    def __len__(self) -> int:
        return 2

    def __getitem__(self, i: int):
        return (self.loci, self.points)[i]

    def __repr__(self) -> str:
        labels = ", ".join(sorted({lc.label for lc in self.loci}))
        pts = ", ".join(p.label for p in self.points)
        tail = f", note={self.note!r}" if self.note else ""
        return (
            f"StabilityChart({self.law!r}, {len(self.loci)} loci [{labels}], {len(self.points)} points [{pts}]{tail})"
        )


LOCUS_SEED_THETAS = 241  # Theta samples of the no-slip curve per lam when the LP / HB loci are seeded


def _locus_seeds(test, in_cos, lo, hi, n_lam, alpha, W_max, n_theta=LOCUS_SEED_THETAS):
    """Approximate zeros of a test function (fold or nutation growth) on the rolling family, at n_lam values of lam.

    At fixed lam the family is the no-slip curve in closed form, W = +-1/sqrt(den), den = (1 - lam) cos Theta +
    lam alpha (exact zeros of `rolling`), so one mapped call evaluates the test function on the whole
    (lam, Theta) sample and its sign changes between neighbouring Theta are the seeds, linearly interpolated:
    rows (W, cos Theta or Theta, lam), ordered by lam, then Theta, then W (the corrector refines them at fixed lam).
    """
    lams = np.linspace(lo, hi, n_lam)
    th = np.linspace(1e-3, np.pi - 1e-3, n_theta)
    LAM, TH = np.meshgrid(lams, th, indexing="ij")
    X = np.cos(TH)
    den = (1 - LAM) * X + LAM * alpha
    found = []
    for sign in (1.0, -1.0):
        with np.errstate(all="ignore"):
            W = sign / np.sqrt(den)
        ok = np.isfinite(W) & (np.abs(W) < W_max)
        vals = np.full(W.shape, np.nan)
        if ok.any():
            Z = np.column_stack([W[ok], X[ok] if in_cos else TH[ok], LAM[ok]])
            with np.errstate(all="ignore"):
                vals[ok] = np.asarray(test.map(len(Z))(Z.T)).ravel()
        a, b = vals[:, :-1], vals[:, 1:]
        with np.errstate(invalid="ignore"):
            change = np.isfinite(a) & np.isfinite(b) & (a * b <= 0) & (a != b)
        for i, k in zip(*np.nonzero(change)):
            t = th[k] + (th[k + 1] - th[k]) * a[i, k] / (a[i, k] - b[i, k])
            lam = lams[i]
            W_t = sign / np.sqrt((1 - lam) * np.cos(t) + lam * alpha)
            found.append((lam, t, W_t, np.array([W_t, np.cos(t) if in_cos else t, lam])))
    found.sort(key=lambda f: f[:3])
    return [f[3] for f in found]


def _vertical_seed(sf, theta_v, sign, lo, hi, alpha, W_max, margin=0.05):
    """A point (W, lam) of the rolling family at the vertical state theta_v, for the sign of W, well inside the
    bounds |W| <= W_max, lo <= lam <= hi; None when the family has no such point.

    On the vertical the family is the closed form W^2 = 1/den, den = (1 - lam) cos(theta_v) + lam alpha (exact
    zeros of `rolling`, so the corrector does not move the seed).  den is linear in lam, so the lam where
    |W| <= W_max / (1 + margin) form one interval; the seed is its first point on a 41-point lam grid (or its
    midpoint when it falls between grid points).  The whole locus is then traced from there: it is the graph
    W(lam), connected in the window.
    """
    c = np.cos(theta_v)
    den_min = ((1 + margin) / W_max) ** 2  # |W| <= W_max / (1 + margin)
    slope, at_lo = alpha - c, c  # den(lam) = c + lam (alpha - c)
    lams = np.linspace(lo, hi, 41)
    ok = c + lams * slope >= den_min
    if ok.any():
        lam = float(lams[np.argmax(ok)])
    else:  # the interval {den >= den_min} may lie between two grid points
        if slope == 0:
            return None
        edge = (den_min - at_lo) / slope
        a, b = (max(lo, edge), hi) if slope > 0 else (lo, min(hi, edge))
        if not a < b:
            return None
        lam = 0.5 * (a + b)
    return np.array([sign / np.sqrt(c + lam * slope), lam])


def nutation_boundary_family(model, lams, **kwargs):
    """The nutation boundaries at each lam of `lams`: a list of (lam, branches), for drawing how they move."""
    return [(float(lam), nutation_boundaries(model, lam=float(lam), **kwargs)) for lam in lams]
