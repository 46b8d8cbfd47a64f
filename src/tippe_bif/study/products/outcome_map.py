"""Where the full top ends over a parameter plane, against the averaged theory (compute item ``outcome_map``, scope
model).

Every cell of the map is one work unit, `tippe_bif.analysis.outcome.outcome_cell` (a full Newton-Euler run until the
motion settles, plus the theory's forecasts), so the cells fan out through `tippe_bif.execution` and a killed run
resumes.  The dry law is mapped once per ``outcome_map.dry_deltas`` entry.  Table ``outcome_map`` (columns
`MAP_COLUMNS` and ``level``, order model, y, x); product ``products/outcome_map/<label>.json`` (the rows, the axes,
the closed-form theory lines of a (lam, spin) map, the agreement fractions); figure ``outcome_map_<label>`` drawn by
`tippe_bif.plots.outcome_map`.  The agreement fractions are notes (run.json and the console).

Adaptive maps (``outcome_map.refine: {levels: K}``, `tippe_bif.analysis.refinement`): the coarse grid x.n by y.n is
level 0; the cells whose corners differ in the class the figure shows (``final``, or ``max_class`` for a law with
pivot torque) are bisected in both axes, down to K levels, on the lattice of the full (n - 1) 2^K + 1 grid.  The
task is *staged*: the runner asks for the units again after each batch and gets the next level's cells, planned from
the results so far (a killed run replays the levels from the unit cache).  Every computed cell is a row, with the
level at which it was computed (0 for a map without refinement); the product also records the cells computed
against the fine grid, and ``products/outcome_map/<label>_fine.npz`` holds the class of every fine-grid node
(``classes``, indices into FINALS; ``x``, ``y`` the fine axes), which the figure draws.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from tippe_bif.analysis.outcome import FINALS, MAP_COLUMNS, outcome_cell
from tippe_bif.execution import Unit
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput
from tippe_bif.study.products._common import has_pivot_torque, model_title, top_keywords
from tippe_bif.study.spec import StudySpec as Study


def _deltas(study: Study, model: str) -> list[float | None]:
    assert study.outcome_map is not None
    return list(study.outcome_map.dry_deltas) if model == "dry" else [None]


def map_label(model: str, delta: float | None) -> str:
    """File label of one map: the model, and for the regularised dry law its delta (``dry_delta1e-06``; the exact
    dry law, delta None, is ``dry``)."""
    return model if delta is None else f"{model}_delta{delta:g}"


def _fixed(study: Study, model: str, delta: float | None) -> dict[str, Any]:
    m = study.outcome_map
    assert m is not None
    fixed = {**top_keywords(study), "eps": study.top.eps_for(model), "tilt": m.tilt, "t_max": m.t_max, "delta": delta}
    if m.spin is not None and "spin" not in (m.x.name, m.y.name):  # a fixed launch spin (e.g. an (alpha, lam) map)
        fixed["spin"] = m.spin
    return fixed


def _unit(
    fixed: dict[str, Any], model: str, delta: float | None, x: tuple[str, float], y: tuple[str, float], phys=None
) -> Unit:
    """The work unit of one cell; phys: the study's top in SI units, whose axes (rpm, degrees, m/s) are converted."""
    from tippe_bif.analysis.inversion import default_spin

    kw = fixed | {"model": model} | _dimensionless_axes({x[0]: x[1], y[0]: y[1]}, phys)
    if "lam" not in kw:
        kw["lam"] = 1.0
    if "spin" not in kw:  # neither an axis nor outcome_map.spin: the spin `invert` would use at this lam
        kw["spin"] = round(float(default_spin("viscous", lam=kw["lam"], alpha=kw["alpha"])), 12)
    label = f"outcome ({map_label(model, delta)}, lam={kw['lam']:g}, spin={kw['spin']:g}, tilt={kw['tilt']:g})"
    return Unit(outcome_cell, kw, label=label)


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
    """The cells of a map without refinement, order y then x."""
    m = study.outcome_map
    assert m is not None
    fixed = _fixed(study, model, delta) | ({"lam": study.lambdas[0]} if study.lambdas else {})
    phys = study.top.physical_top()
    return [
        _unit(fixed, model, delta, (m.x.name, xv), (m.y.name, yv), phys) for yv in m.y.values() for xv in m.x.values()
    ]


def _fine_axis(axis, levels: int) -> list[float]:
    """The values of the finest lattice along one axis (the coarse values are every 2^levels-th)."""
    n = (axis.n - 1) * 2**levels + 1
    return [float(f"{v:.12g}") for v in np.linspace(axis.min, axis.max, n)]


def colour_key(model: str) -> str:
    """The class a map shows (and refines on): how far a law with pivot torque got, else where the top ended."""
    return "max_class" if has_pivot_torque(model) else "final"


def _refined(study: Study, model: str, delta: float | None, results: Callable[[list[Unit]], list | None]):
    """(RefinedGrid, {node: Unit}) of an adaptive map; results(units) -> their results, or None if not all in."""
    from tippe_bif.analysis.refinement import refine_grid

    m = study.outcome_map
    assert m is not None and m.refine is not None
    levels = m.refine.levels
    xs, ys = _fine_axis(m.x, levels), _fine_axis(m.y, levels)
    fixed = _fixed(study, model, delta) | ({"lam": study.lambdas[0]} if study.lambdas else {})
    key = colour_key(model)
    phys = study.top.physical_top()
    units: dict[tuple[int, int], Unit] = {}

    def classes_of(nodes, level):
        batch = [_unit(fixed, model, delta, (m.x.name, xs[i]), (m.y.name, ys[j]), phys) for i, j in nodes]
        units.update(zip(nodes, batch))
        got = results(batch)
        return None if got is None else [r[key] for r in got]

    grid = refine_grid(m.x.n, m.y.n, levels, classes_of)
    return grid, units


def units_outcome_map(study: Study, model: str, lam: float | None, results: Results) -> list[Unit]:
    """The cells to compute: every cell of a plain map; of an adaptive map, the levels planned from the results so
    far (staged: the runner calls this again after each batch)."""
    m = study.outcome_map
    assert m is not None
    if m.refine is None:
        return [u for delta in _deltas(study, model) for u in _units(study, model, delta)]

    def planned(units: list[Unit]) -> list | None:  # None if a result is not in yet: the plan stops there
        return [results[u] for u in units] if all(u in results for u in units) else None

    return [u for delta in _deltas(study, model) for u in _refined(study, model, delta, planned)[1].values()]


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
    if {m.x.name, m.y.name} == {"alpha", "lam"}:  # the parameter chart's plane: its curves, from the continuation
        from tippe_bif.study.products.parameter_chart import chart_lines

        return chart_lines(m.x.model_dump(), m.y.model_dump(), top_keywords(study))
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


def _refined_rows(
    study: Study, model: str, grid, units, results: Results
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The rows of an adaptive map (order y, then x; each with its level) and its refinement record."""
    from tippe_bif.analysis.refinement import fine_classes

    m = study.outcome_map
    assert m is not None and m.refine is not None
    level_of = grid.level_of()
    nodes = sorted(level_of, key=lambda n: (n[1], n[0]))
    cells = [{k: results[units[n]][k] for k in MAP_COLUMNS} | {"level": level_of[n]} for n in nodes]
    key = colour_key(model)
    known = {n: FINALS.index(results[units[n]][key]) for n in nodes}
    levels = m.refine.levels
    fine = {
        "classes": fine_classes(m.x.n, m.y.n, levels, known).astype(np.int8),
        "x": np.array(_fine_axis(m.x, levels)),
        "y": np.array(_fine_axis(m.y, levels)),
    }
    record = {
        "levels": levels,
        "computed": grid.computed,
        "fine_grid": grid.fine_nodes,
        "fraction": round(grid.computed / grid.fine_nodes, 6),
        "per_level": [len(level) for level in grid.nodes],
    }
    return cells, {"refine": record, "fine": fine}


def task_outcome_map(study: Study, model: str, lam: float | None, results: Results) -> TaskOutput:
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
        extra: dict[str, Any] = {}
        if m.refine is None:
            cells = [{k: results[u][k] for k in MAP_COLUMNS} | {"level": 0} for u in _units(study, model, delta)]
        else:
            grid, units = _refined(study, model, delta, lambda batch: [results[u] for u in batch])
            cells, extra = _refined_rows(study, model, grid, units, results)
            products[f"outcome_map/{label}_fine.npz"] = extra.pop("fine")
            extra["fine"] = f"outcome_map/{label}_fine"
            notes.append(
                f"outcome map {label}: {grid.computed} cells computed of the {grid.fine_nodes} of the full fine grid "
                f"({grid.computed / grid.fine_nodes:.1%}, refined {m.refine.levels} levels)"
            )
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
            "colour_by": colour_key(model),
            "rows": cells,
            "lines": lines,
            "agreement": agree,
            **extra,
        }
        figures[f"outcome_map_{label}"] = FigureSpec(
            "outcome_map:render_outcome_map", {"product": f"outcome_map/{label}"}
        )
        text = f"outcome map {label}: the sliding theory agrees with the full motion in {agree['sliding_theory']:.0%}"
        if model == "dry":
            text += f", with the sticking criterion in {agree['with_sticking']:.0%}"
        notes.append(text + f" of {agree['cells']} cells ({agree['settled']:.0%} settled)")
    return TaskOutput({"outcome_map": rows}, figures, notes, products)


def _needs(study: Study) -> tuple[str, str] | None:
    if study.outcome_map is None:
        return "compute.outcome_map", "needs 'outcome_map' {x: {name, min, max, n}, y: {...}}"
    return None


OUTCOME_MAP = Product(
    "outcome_map",
    "model",
    task_outcome_map,
    units_outcome_map,
    staged=True,
    renderers=("outcome_map",),
    default=lambda study: study.outcome_map is not None,
    needs=_needs,
    step_control="none",
)


__all__ = [
    "OUTCOME_MAP",
    "units_outcome_map",
    "task_outcome_map",
    "theory_lines",
    "agreement",
    "map_label",
    "colour_key",
]
