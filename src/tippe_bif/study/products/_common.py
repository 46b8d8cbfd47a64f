"""Helpers shared by the product modules: the top's keywords, tidy rows of traced curves, the curve units.

Private to `tippe_bif.study.products`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from tippe_bif.execution import Unit
from tippe_bif.stored import curve_data
from tippe_bif.study.spec import StudySpec as Study


def top_keywords(study: Study) -> dict[str, float]:
    return {"alpha": study.top.alpha, "mu": study.top.mu, "rho": study.top.rho}


def time_unit_s(study: Study) -> float | None:
    """The time unit T = sqrt(A/(m g a)) in seconds of a physical top (None for a dimensionless one)."""
    physical = study.top.physical_top()
    return None if physical is None else physical.time_unit


def has_pivot_torque(model: str) -> bool:
    from tippe_bif.model.friction import get_friction_law

    return get_friction_law(model).has_pivot_torque


def model_title(model: str) -> str:
    from tippe_bif.model.friction import get_friction_law

    return get_friction_law(model).title


def slug_number(x: float) -> str:
    return f"{x:g}"


# ------------------------------------------------------------------------------------------ work units
def traced_curves(trace: Callable[..., Any], model: str, **kwargs: Any) -> list[dict[str, Any]]:
    """The curves traced by the physics function `trace`, as stored curve documents (the curve work units' body)."""
    for name in ("window", "grid", "lam_range"):
        if name in kwargs and kwargs[name] is not None:
            kwargs[name] = tuple(kwargs[name])
    return [curve_data(branch) for branch in trace(model, **kwargs)]


def curve_unit(
    work: Callable[..., list[dict[str, Any]]],
    name: str,
    study: Study,
    model: str,
    lam: float,
    *,
    amplitude: bool = True,
) -> Unit:
    """The unit `work` (a curve work unit of `tippe_bif.study.products.curve_units`) at (model, λ); name: its
    label (the physics function it calls)."""
    study.top_parameters(lam)  # validates the whole parameter set (ParameterError -> exit 2) before anything runs
    kwargs: dict[str, Any] = {
        "model": model,
        "lam": lam,
        **top_keywords(study),
        "window": list(study.window.as_tuple()),
        "grid": list(study.numerics.grid),
    }
    if amplitude:
        kwargs["amplitude"] = study.numerics.amplitude
    return Unit(work, with_continuation(kwargs, study), label=f"{name} ({model}, lam={lam:g})")


def with_continuation(kwargs: dict[str, Any], study: Study) -> dict[str, Any]:
    """kwargs with the study's continuation step control added, only when set, so that default runs keep their
    unit keys."""
    control = study.numerics.step_control()
    if control:
        kwargs["continuation"] = control
    return kwargs


# ------------------------------------------------------------------------------------------ tidy rows
_KIND_SLUG = {
    "equilibria": "equilibrium",
    "nutation boundary": "nutation_boundary",
    "no-slip curve": "no_slip",
    "nullcline dW=0": "nullcline_dW",
    "nullcline dTheta=0": "nullcline_dTheta",
    "rolling family": "rolling_family",
}
_LABEL_PRIORITY = {"BP": 0, "LP": 1, "HB": 2, "UZ": 3, "EP": 9}
_NO_STABILITY = ("nullcline dW=0", "nullcline dTheta=0")


def _finite(x) -> bool:
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def _f(x) -> float | None:
    return float(x) if _finite(x) else None


def curve_rows(
    branches: Sequence, base: Mapping[str, Any], coords: Sequence[str] = ("W", "theta"), counters: dict | None = None
):
    """(points, specials, ends, notes) of a list of CurveBranch objects.

    base: leading columns of every row.  coords: the per-point arrays written (the special points'
    attributes of the same names).  counters: branch numbering per kind, shared between calls so that
    (kind, branch) stays unique within one (model, λ).
    """

    counters = {} if counters is None else counters
    points, specials, ends, notes = [], [], [], []
    dropped_pts = dropped_sp = 0
    for br in branches:
        kind = _KIND_SLUG.get(br.kind, br.kind.replace(" ", "_"))
        b = counters.get(kind, 0)
        counters[kind] = b + 1
        arrays = {c: np.asarray(getattr(br, c), dtype=float) for c in coords}
        n = len(br)
        stable = np.asarray(br.stable, dtype=bool)
        ok = np.ones(n, dtype=bool)
        for a in arrays.values():
            ok &= np.isfinite(a)
        dropped_pts += int((~ok).sum())
        # the continuation inserts its special points into the branch: find them by exact coordinates
        at: dict[int, list[str]] = {}
        sp_rows = []
        for sp in br.special_points:
            vals = {c: getattr(sp, c, None) for c in coords}
            if not all(_finite(v) for v in vals.values()):
                dropped_sp += 1
                continue
            hit = np.ones(n, dtype=bool)
            for c, v in vals.items():
                hit &= arrays[c] == float(v)  # type: ignore[arg-type]  # finite: checked above
            idx = np.flatnonzero(hit & ok)
            k = int(idx[0]) if idx.size else None
            if k is not None:
                at.setdefault(k, []).append(sp.label)
            sp_rows.append(
                {
                    **base,
                    "kind": kind,
                    "branch": b,
                    "point": k,
                    "label": str(sp.label),
                    **{c: float(v) for c, v in vals.items()},  # type: ignore[arg-type]
                    "test_value": _f(sp.test_value),
                    "note": str(sp.note or ""),
                }
            )
        specials += sp_rows
        for k_np in np.flatnonzero(ok):
            k = int(k_np)
            labels = sorted(set(at.get(k, ())), key=lambda lb: (_LABEL_PRIORITY.get(lb, 5), lb))
            points.append(
                {
                    **base,
                    "kind": kind,
                    "branch": b,
                    "point": k,
                    **{c: float(arrays[c][k]) for c in coords},
                    "stable": None if br.kind in _NO_STABILITY else bool(stable[k]),
                    "label": labels[0] if labels else "",
                }
            )
        reasons = list(br.stop_reasons or [])
        first, last = np.flatnonzero(ok)[[0, -1]] if ok.any() else (None, None)
        end = {**base, "kind": kind, "branch": b, "points": int(ok.sum()), "closed": bool(br.closed)}
        for side, k, reason in (
            ("start", first, reasons[0] if len(reasons) >= 2 else ""),
            ("end", last, reasons[-1] if reasons else ""),
        ):
            for c in coords:
                end[f"{side}_{c}"] = float(arrays[c][k]) if k is not None else None
            end[f"{side}_stop_reason"] = reason
        ends.append(end)
    if dropped_pts:
        notes.append(f"{dropped_pts} non-finite curve point(s) dropped")
    if dropped_sp:
        notes.append(f"{dropped_sp} special point(s) with non-finite coordinates dropped")
    return points, specials, ends, notes


def locus_rows(loci: list[dict], model: str, top: dict) -> tuple[list[dict], int]:
    """The rows of ``stability_chart.csv`` of stored loci (as `chart_loci` returns them) and the number of
    non-finite points dropped; also `tippe_bif.display.ChartDisplay.to_frame`."""
    rows, dropped = [], 0
    for i, lc in enumerate(loci):
        arrs = [np.asarray(lc[a], dtype=float) for a in ("lam", "L", "W", "theta")]
        ok = np.all([np.isfinite(a) for a in arrs], axis=0)
        dropped += int((~ok).sum())
        reasons = lc["stop_reasons"]
        for k in np.flatnonzero(ok):
            rows.append(
                {
                    "model": model,
                    "locus": lc["label"],
                    "locus_id": i,
                    "note": lc["note"],
                    "point": int(k),
                    **top,
                    "lam": float(arrs[0][k]),
                    "L": float(arrs[1][k]),
                    "W": float(arrs[2][k]),
                    "theta": float(arrs[3][k]),
                    "stop_reason": (
                        reasons[0]
                        if k == 0 and len(reasons) >= 2
                        else reasons[-1]
                        if k == len(ok) - 1 and reasons
                        else ""
                    ),
                }
            )
    return rows, dropped


def base_columns(study: Study, model: str, lam: float | None, **extra) -> dict[str, Any]:
    out: dict[str, Any] = {"model": model}
    if lam is not None:
        out["lam"] = lam
    out.update(extra)
    out.update(top_keywords(study))
    out["eps"] = study.top.eps_for(model)
    out["amplitude"] = study.numerics.amplitude
    return out


def curve_tables(prefix: str, rows) -> dict[str, list]:
    """The three tables of a curve product: points, special points, one row per branch (ends, stop reasons)."""
    points, specials, ends, _ = rows
    return {prefix: points, f"{prefix}_special_points": specials, f"{prefix}_branches": ends}


def finite(x) -> bool:
    return _finite(x)


def finite_or_none(x) -> float | None:
    return _f(x)


__all__ = [
    "base_columns",
    "curve_rows",
    "curve_tables",
    "curve_unit",
    "finite",
    "finite_or_none",
    "has_pivot_torque",
    "locus_rows",
    "model_title",
    "slug_number",
    "top_keywords",
    "traced_curves",
]
