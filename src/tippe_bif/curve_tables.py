"""The tidy rows of traced curves and loci: the study's curve tables and the results' ``.to_frame()``.

One row function per table, shared by the study's products (`tippe_bif.study.products`) and the notebook display
(`tippe_bif.display`), so that a DataFrame of an API result has the columns of the study's CSV.

* `curve_rows`: a list of traced curves -> rows of ``<prefix>.csv`` (one per finite point, labelled with its
  special point), ``<prefix>_special_points.csv`` and ``<prefix>_branches.csv`` (ends and stop reasons).
* `locus_doc`, `locus_rows`: a locus of the (lam, L) chart as stored, and the rows of ``stability_chart.csv``.

Imports nothing of the package: the rows read the attributes of the curve types (`tippe_bif.curve`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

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
    """(points, specials, ends, notes) of a list of traced curves (`tippe_bif.curve.Curve`, or any object with
    its attributes: kind, stable, special_points with index, stop_reasons, closed and the coords).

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
        # every special point is a point of its branch: its index says which (None: off the curve's points, or
        # at a point dropped as non-finite)
        at: dict[int, list[str]] = {}
        sp_rows = []
        for sp in br.special_points:
            vals = {c: getattr(sp, c, None) for c in coords}
            if not all(_finite(v) for v in vals.values()):
                dropped_sp += 1
                continue
            k: int | None = int(sp.index) if 0 <= sp.index < n and ok[sp.index] else None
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


def finite(x) -> bool:
    """A finite number (not None, not NaN or infinite, and convertible to float)."""
    return _finite(x)


def finite_or_none(x) -> float | None:
    """float(x) if finite, else None (a CSV cell left empty)."""
    return _f(x)


LOCUS_ARRAYS = ("lam", "L", "W", "theta")


def locus_doc(locus: Any) -> dict[str, Any]:
    """The stored document of one locus of the (lam, L) chart (`tippe_bif.analysis.stability_chart.Locus`)."""
    return {
        "label": str(locus.label),
        "note": getattr(locus, "note", ""),
        "stop_reasons": list(getattr(locus, "stop_reasons", None) or []),
        **{a: np.asarray(getattr(locus, a), dtype=float) for a in LOCUS_ARRAYS},
    }


def locus_rows(loci: list[dict], model: str, top: dict) -> tuple[list[dict], int]:
    """The rows of ``stability_chart.csv`` of stored loci (`locus_doc`) and the number of non-finite points
    dropped."""
    rows, dropped = [], 0
    for i, lc in enumerate(loci):
        arrs = [np.asarray(lc[a], dtype=float) for a in LOCUS_ARRAYS]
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


__all__ = ["curve_rows", "finite", "finite_or_none", "locus_doc", "locus_rows"]
