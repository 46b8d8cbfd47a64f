"""Where the full top ends over a parameter plane, against the averaged theory (compute item ``outcome_map``, scope
model).

Every cell of the map is one work unit, `tippe_bif.analysis.outcome.outcome_cell` (a full Newton-Euler run until the
motion settles, plus the theory's forecasts), so the cells fan out through `tippe_bif.execution` and a killed run
resumes.  The dry law is mapped once per ``outcome_map.dry_deltas`` entry.  Table ``outcome_map`` (columns
`MAP_COLUMNS`, order model, y, x); product ``products/outcome_map/<label>.json`` (the rows, the axes, the closed-form
theory lines of a (lam, spin) map, the agreement fractions); figure ``outcome_map_<label>`` drawn by
`tippe_bif.plots.outcome_map`.  The agreement fractions are notes (run.json and the console).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tippe_bif.analysis.outcome import FINALS, MAP_COLUMNS, outcome_cell
from tippe_bif.execution import Unit
from tippe_bif.study.contract import FigureSpec, TaskOutput
from tippe_bif.study.products._common import has_pivot_torque, model_title, top_keywords
from tippe_bif.study.schema import Study
from tippe_bif.study.units import result


def _deltas(study: Study, model: str) -> list[float | None]:
    assert study.outcome_map is not None
    return list(study.outcome_map.dry_deltas) if model == "dry" else [None]


def map_label(model: str, delta: float | None) -> str:
    """File label of one map: the model, and for the regularised dry law its delta (``dry_delta1e-06``; the exact
    dry law, delta None, is ``dry``)."""
    return model if delta is None else f"{model}_delta{delta:g}"


def _cell_kwargs(study: Study, model: str, delta: float | None) -> list[dict[str, Any]]:
    from tippe_bif.analysis.inversion import default_spin

    m = study.outcome_map
    assert m is not None
    fixed: dict[str, Any] = {
        **top_keywords(study),
        "eps": study.top.eps_for(model),
        "tilt": m.tilt,
        "t_max": m.t_max,
        "delta": delta,
    }
    phys = study.top.physical_top()
    out = []
    for yv in m.y.values():
        for xv in m.x.values():
            kw = fixed | {"model": model} | _dimensionless_axes({m.x.name: xv, m.y.name: yv}, phys)
            if "lam" not in kw:
                kw["lam"] = study.lambdas[0] if study.lambdas else 1.0
            if "spin" not in kw:  # not an axis: the spin `invert` would use at this lam
                kw["spin"] = round(float(default_spin("viscous", lam=kw["lam"], alpha=kw["alpha"])), 12)
            out.append(kw)
    return out


def _dimensionless_axes(values: dict[str, float], phys) -> dict[str, float]:
    """Axis values as outcome_cell keywords: spin_rpm -> spin (1/T), tilt_deg -> tilt (rad); the others as given."""
    out = {}
    for name, v in values.items():
        if name == "spin_rpm":
            out["spin"] = round(phys.spin_dimensionless(rpm=v), 12)
        elif name == "tilt_deg":
            out["tilt"] = round(float(np.radians(v)), 12)
        else:
            out[name] = v
    return out


def physical_columns(row: dict[str, Any], phys) -> dict[str, Any]:
    """The row of a top in SI units in its units: launch spin (rpm), tilt (degrees), times (s)."""
    seconds = {k: (None if row[k] is None else phys.seconds(row[k])) for k in ("t_half", "t_stick", "t_end")}
    return {
        "spin_rpm": phys.spin_rpm(row["spin"]),
        "tilt_deg": float(np.degrees(row["tilt"])),
        **{f"{k}_s": v for k, v in seconds.items()},
    }


def _units(study: Study, model: str, delta: float | None) -> list[Unit]:
    units = []
    for kw in _cell_kwargs(study, model, delta):
        label = f"outcome ({map_label(model, delta)}, lam={kw['lam']:g}, spin={kw['spin']:g}, tilt={kw['tilt']:g})"
        units.append(Unit(outcome_cell, kw, label=label))
    return units


def units_outcome_map(study: Study, model: str, lam: float | None = None) -> list[Unit]:
    return [u for delta in _deltas(study, model) for u in _units(study, model, delta)]


def agreement(rows: list[dict[str, Any]]) -> dict[str, float]:
    n = len(rows)
    return {
        "cells": n,
        "sliding_theory": sum(bool(r["agrees"]) for r in rows) / n,
        "with_sticking": sum(bool(r["agrees_with_sticking"]) for r in rows) / n,
        "settled": sum(bool(r["settled"]) for r in rows) / n,
        **{f"final_{f}": sum(r["final"] == f for r in rows) / n for f in FINALS},
    }


def theory_lines(study: Study) -> dict[str, Any]:
    """The averaged theory's lines in the map's plane (closed forms; only for a (lam, spin) map).

    upright_threshold: n0(lam) = (1 - alpha)/sqrt(1 - lam + lam alpha); inverted_threshold: the launch spin whose
    Jellett constant L = lam n (cos tilt - alpha) leaves inverted spinning at n' = L/(lam (1 + alpha)) above its
    threshold (1 + alpha)/sqrt(lam (1 + alpha) - 1); window: lam = 1/(1 + alpha), 1/(1 - alpha).
    """
    from tippe_bif.analysis.vertical import rolling_family_vertical_spins

    m, alpha = study.outcome_map, study.top.alpha
    assert m is not None
    if {m.x.name, m.y.name} != {"lam", "spin"}:
        return {}
    lam_axis = m.x if m.x.name == "lam" else m.y
    lams = np.linspace(lam_axis.min, lam_axis.max, 400)
    up, inv = [], []
    for lam in lams:
        th = rolling_family_vertical_spins(float(lam), alpha)
        up.append(th["upright"][0] if th["upright"] else np.nan)
        inv.append(th["inverted"][0] * (1 + alpha) / (np.cos(m.tilt) - alpha) if th["inverted"] else np.nan)

    def line(values):
        y = np.asarray(values)
        ok = np.isfinite(y)
        xs, ys = [round(float(v), 12) for v in lams[ok]], [round(float(v), 12) for v in y[ok]]
        return {"x": xs, "y": ys} if m.x.name == "lam" else {"x": ys, "y": xs}

    window = [round(w, 12) for w in (1 / (1 + alpha), 1 / (1 - alpha)) if lam_axis.min <= w <= lam_axis.max]
    return {
        "upright_threshold": line(up),
        "inverted_threshold": line(inv),
        "window": window if m.x.name == "lam" else [],
    }


def task_outcome_map(study: Study, model: str, lam: float | None = None) -> TaskOutput:
    """The outcome map of one law (the dry law once per delta): rows, product, figure, agreement notes."""
    m = study.outcome_map
    assert m is not None
    rows: list[dict[str, Any]] = []
    figures: dict[str, FigureSpec] = {}
    products: dict[str, Any] = {}
    notes: list[str] = []
    lines = theory_lines(study)
    for delta in _deltas(study, model):
        label = map_label(model, delta)
        cells = [{k: result(u)[k] for k in MAP_COLUMNS} for u in _units(study, model, delta)]
        phys = study.top.physical_top()
        if phys is not None:  # a top in SI units: its launch and its times in rpm, degrees and seconds as well
            cells = [c | physical_columns(c, phys) for c in cells]
        rows += cells
        agree = agreement(cells)
        exact = model == "dry" and delta is None  # Coulomb's law itself: stick-slip with located events
        title = model_title(model) + (", exact stick-slip" if exact else "" if delta is None else f", δ = {delta:g}")
        products[f"outcome_map/{label}.json"] = {
            "model": model,
            "title": title,
            "delta": delta,
            "x": m.x.model_dump(),
            "y": m.y.model_dump(),
            "tilt": m.tilt,
            "coulomb_limit": exact or (model == "dry" and delta is not None and delta <= 1e-4),
            # a law with pivot torque is judged on how far it got (it falls back once its spin is drained)
            "colour_by": "max_class" if has_pivot_torque(model) else "final",
            "rows": cells,
            "lines": lines,
            "agreement": agree,
        }
        figures[f"outcome_map_{label}"] = FigureSpec(
            "outcome_map:render_outcome_map", {"product": f"outcome_map/{label}"}
        )
        text = f"outcome map {label}: the sliding theory agrees with the full motion in {agree['sliding_theory']:.0%}"
        if model == "dry":
            text += f", with the sticking criterion in {agree['with_sticking']:.0%}"
        notes.append(text + f" of {agree['cells']} cells ({agree['settled']:.0%} settled)")
    return TaskOutput({"outcome_map": rows}, figures, notes, products)


__all__ = ["units_outcome_map", "task_outcome_map", "theory_lines", "agreement", "map_label"]
