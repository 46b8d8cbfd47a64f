"""What the curve analyses share: the window and lam-range checks, step control, the slow functions evaluated
along a traced curve, the stability flags, the special points relabelled from the core's, and the seed tracer.

Used by `plane_curves` (equilibria, nutation boundaries, organising curves), `lambda_family` (the rolling family
in lam), `stability_chart` (the loci in (lam, L)) and `parameter_space` (the family in any parameter).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.curve import CurvePoint
from tippe_bif.model.averaged import VERTICAL_GUARD  # |sin Theta| below which rates are rounding noise
from tippe_bif.model.parameters import DEFAULT_WINDOW, TopParameters
from tippe_bif.numerics import ContinuationSettings, continue_branch


def check_window(window):
    w = tuple(float(v) for v in (window if window is not None else DEFAULT_WINDOW))
    if len(w) != 4 or not (w[0] < w[1] and w[2] < w[3]):
        raise AnalysisError(
            f"window must be (W_min, W_max, theta_min, theta_max) with min < max; got {window!r}", "window"
        )
    if w[2] < 0 or w[3] > np.pi:
        raise AnalysisError(f"window theta range must lie in [0, pi]; got {w[2]:g} .. {w[3]:g}", "window")
    return w


def top_and_params(lam, alpha, mu, rho):
    top = TopParameters(lam, alpha, mu, rho)
    return top, {"lam": top.lam, "alpha": top.alpha, "mu": top.mu, "rho": top.rho}


def evaluate_along(sf, name, X):
    """A slow function along a curve (rows of X = (W, Theta[, lam])); NaN within VERTICAL_GUARD of the vertical."""
    fn = sf[name].map(len(X))
    with np.errstate(all="ignore"):
        vals = np.array(fn(X.T)).ravel()
    if name in ("sigma", "growth"):
        vals = np.where(np.abs(np.sin(X[:, 1])) < VERTICAL_GUARD, np.nan, vals)
    return vals


def stable_flags(sigma, growth):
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


def stability_change(stable, index) -> str:
    """How the branch's stable flag changes across a special point (it sits at `index` of the arrays)."""
    if stable is None or index <= 0 or index >= len(stable) - 1:
        return ""
    before, after = bool(stable[index - 1]), bool(stable[index + 1])
    if before == after:
        return ""
    return "stable -> unstable" if before else "unstable -> stable"


def relabel_special_points(core_branch, rename, lam_index=None, stable=None):
    pts = []
    for sp in core_branch.special_points:
        label = rename.get(sp.label, sp.label)
        change = stability_change(stable, sp.index)
        note = "; ".join(v for v in (sp.note, change) if v)
        pts.append(
            CurvePoint(
                label=label,
                W=float(sp.x[0]),
                theta=float(sp.x[1]),
                test_value=float(sp.test_value),
                note=note,
                lam=float(sp.x[lam_index]) if lam_index is not None else None,
                index=int(sp.index),
                stability_change=change,
            )
        )
    return tuple(pts)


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
        raise AnalysisError(
            f"continuation: unknown key(s) {unknown}; allowed: {', '.join(STEP_CONTROL_KEYS)}", "continuation"
        )
    values: dict = {k: (int(v) if k == "max_points" else float(v)) for k, v in continuation.items()}
    return dataclasses.replace(base, **values)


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


def trace_new_branches(
    problem, seeds, traced, scale=(1.0, 0.2, 0.2), cover=0.05, hold=None, settings=LAMBDA_CONTINUATION_SETTINGS
):
    """Trace each seed not already within `cover` (scaled by `scale`) of a branch in `traced`; `traced` grows."""
    div = np.asarray(scale)

    def near(Y, seed):
        return np.min(np.linalg.norm((Y - seed) / div, axis=1))

    for br, _ in trace_from_seeds(problem, seeds, settings, near=near, cover=cover, traced=traced, hold=hold):
        yield br


def check_lam_range(lam_range, alpha, mu, rho):
    lo, hi = (float(v) for v in lam_range)
    if not (0 < lo < hi <= 2):
        raise AnalysisError(f"lam_range must satisfy 0 < min < max <= 2; got {lam_range!r}", "lam_range")
    TopParameters(lo, alpha, mu, rho), TopParameters(hi, alpha, mu, rho)
    return lo, hi
