"""The classification of tops in a plane of two parameters (compute item ``parameter_chart``, scope model).

Regions: `tippe_bif.classify` at every node of the chart's grid (x.n by y.n), each labelled "<Ueda group>,
<tilted family>".  Bounding curves, all from the two-parameter continuation: the group borders (the BP0 / BPpi
loci at L -> infinity, `group_boundaries`), the LP-BP loci (where the fold of the family is born on a vertical
state: the borders of "one fold") and, with ``parameter_chart.L``, the loci of BP0, BPpi and LP at that Jellett
constant.  The study's top is marked at each λ of ``lambdas`` (when lam is an axis; else at its own point).

Tables ``parameter_chart`` (one row per grid node), ``parameter_chart_loci`` (the curves' points),
``parameter_chart_points`` (the curves' special points and the marked tops).  Figure ``parameter_chart_<model>``
drawn from ``products/parameter_chart/<model>.json`` (format: `tippe_bif.plots.parameter_chart`).  Work units: one
row of the grid per y value, the curves per model.  Viscous and dry friction share the chart; a law with pivot
torque (Contensou) has no rolling family, so no chart (a note says so).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tippe_bif.analysis.classification import classify
from tippe_bif.analysis.parameter_space import group_boundaries, locus
from tippe_bif.curve_tables import finite_or_none
from tippe_bif.execution import Unit
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput
from tippe_bif.study.products._common import has_pivot_torque, model_title, top_keywords
from tippe_bif.study.spec import StudySpec as Study

TABLES = ("parameter_chart", "parameter_chart_loci", "parameter_chart_points")
PARAMETERS = ("lam", "alpha", "mu", "rho")
START_VALUES = 6  # values of p2 at which the loci are located and started (pieces of one locus are merged)
LOCUS_KINDS_AT_L = ("BP0", "BPpi", "LP")


# ------------------------------------------------------------------------------------------ work units
def chart_row(model: str, *, x_name: str, x_values: list, fixed: dict) -> list[dict[str, Any]]:
    """WORK UNIT: the classification at every x of one grid row (`fixed` holds the other parameters)."""
    rows = []
    for x in x_values:
        top = dict(fixed, **{x_name: float(x)})
        c = classify(model, **top)
        rows.append(
            {
                **{k: float(top[k]) for k in PARAMETERS},
                "ueda_group": c.ueda_group,
                "tilted_family": c.tilted_family,
                "region": f"{c.ueda_group}, {c.tilted_family}",
                "L_upright": c.L_upright,
                "L_inverted": c.L_inverted,
                "fold_L": None if c.fold is None else c.fold.L,
                "fold_W": None if c.fold is None else c.fold.W,
                "fold_theta": None if c.fold is None else c.fold.theta,
                "hanging_angle": c.hanging_angle,
                "note": c.note,
            }
        )
    return rows


def _locus_doc(lo, fixed: dict) -> dict[str, Any]:
    p1, p2 = lo.vary
    n = len(lo)
    values = {k: np.full(n, float(v)) for k, v in fixed.items() if k in PARAMETERS} | {p1: lo.p1, p2: lo.p2}

    def pt(sp):
        at = {k: float(v) for k, v in fixed.items() if k in PARAMETERS} | {p1: sp.p1, p2: sp.p2}
        return {
            "label": sp.label,
            **at,
            "L": finite_or_none(sp.L),
            "W": finite_or_none(sp.W if abs(sp.W) < 1e5 else None),
            "theta": sp.theta,
            "note": sp.note,
        }

    return {
        "kind": lo.kind,
        "note": lo.note,
        "stop_reasons": list(lo.stop_reasons),
        "residual": lo.residual,
        **{k: np.asarray(values[k], float) for k in PARAMETERS},
        "L": np.where(np.isfinite(lo.L), lo.L, np.nan),
        "W": np.where(np.abs(lo.W) < 1e5, lo.W, np.nan),  # W -> infinity on the group borders
        "theta": np.asarray(lo.theta, float),
        "special_points": [pt(sp) for sp in lo.special_points],
    }


def _merge(loci: list, scale: tuple[float, float]) -> list:
    """Loci started at several p2 values trace the same curve more than once: keep the first of each."""
    kept: list = []
    for lo in loci:
        same = False
        for k in kept:
            if k.kind != lo.kind or k.note != lo.note:
                continue
            d = np.hypot((k.p1[:, None] - lo.p1[None, ::7]) / scale[0], (k.p2[:, None] - lo.p2[None, ::7]) / scale[1])
            if np.median(d.min(axis=0)) < 0.02:
                same = True
                break
        if not same:
            kept.append(lo)
    return kept


def chart_curves(model: str, *, x: dict, y: dict, L: float | None, fixed: dict) -> list[dict[str, Any]]:
    """WORK UNIT: the chart's bounding curves (module docstring) as locus documents, in a fixed order."""
    names = (x["name"], y["name"])
    ranges = {x["name"]: (x["min"], x["max"]), y["name"]: (y["min"], y["max"])}
    docs: list[dict[str, Any]] = []
    borders = group_boundaries(vary=names, ranges=(ranges[names[0]], ranges[names[1]]), **fixed)
    docs += [_locus_doc(b, fixed) for b in borders]

    def traced(kind, vary, **kw):
        p1, p2 = vary
        found = []
        lo, hi = ranges[p2]
        # evenly and geometrically spaced: small alpha has loci (the inverted LP-BP) that large alpha has not
        starts = np.linspace(lo, hi, START_VALUES + 2)[1:-1]
        if lo > 0:
            starts = np.concatenate([starts, np.geomspace(lo, hi, START_VALUES + 2)[1:-1]])
        for q2 in starts:
            try:
                found += locus(model, kind, vary=vary, ranges=(ranges[p1], ranges[p2]), **dict(fixed, **{p2: q2}), **kw)
            except (ValueError, RuntimeError):
                continue  # nothing located at this start value (e.g. no LP-BP on the inverted state at large alpha)
        span = (ranges[p1][1] - ranges[p1][0], ranges[p2][1] - ranges[p2][0])
        return _merge(found, span)

    if "lam" in names or "alpha" in names:
        p1 = "lam" if "lam" in names else "alpha"
        p2 = names[1] if names[0] == p1 else names[0]
        docs += [_locus_doc(lo, fixed) for lo in traced("LP-BP", (p1, p2))]
    if L is not None:
        for kind in LOCUS_KINDS_AT_L:
            docs += [_locus_doc(lo, dict(fixed, L=L)) for lo in traced(kind, names, L=L)]
    return docs


def chart_lines(x: dict, y: dict, top: dict) -> dict[str, Any]:
    """The chart's L-independent curves in an (alpha, lam) plane as the outcome map's theory lines: {key: {x, y}}
    (one polyline each: the group borders, and the first piece of each LP-BP locus)."""
    curves = chart_curves("viscous", x=x, y=y, L=None, fixed={k: v for k, v in top.items() if k not in ("alpha",)})
    keys = {
        ("BP0", "L ->"): "group_border_upright",
        ("BPpi", "L ->"): "group_border_inverted",
        ("LP-BP", "upright"): "lp_bp_upright",
        ("LP-BP", "inverted"): "lp_bp_inverted",
    }
    out: dict[str, Any] = {}
    for c in curves:
        key = next((v for (kind, note), v in keys.items() if c["kind"] == kind and c["note"].startswith(note)), None)
        if key and key not in out:
            out[key] = {
                "x": [round(float(v), 12) for v in c[x["name"]]],
                "y": [round(float(v), 12) for v in c[y["name"]]],
            }
    return out


# ------------------------------------------------------------------------------------------ units and task
def _fixed(study: Study) -> dict[str, float]:
    pc = study.parameter_chart
    assert pc is not None
    fixed: dict[str, float] = dict(top_keywords(study))
    if pc.lam is not None:
        fixed["lam"] = pc.lam
    return {k: v for k, v in fixed.items() if k not in (pc.x.name, pc.y.name)}


def _row_units(study: Study, model: str) -> list[Unit]:
    pc = study.parameter_chart
    assert pc is not None
    out = []
    for yv in pc.y.values():
        fixed = dict(_fixed(study), **{pc.y.name: yv})
        kwargs = {"model": model, "x_name": pc.x.name, "x_values": pc.x.values(), "fixed": fixed}
        out.append(Unit(chart_row, kwargs, label=f"parameter chart row ({model}, {pc.y.name}={yv:g})"))
    return out


def _curves_unit(study: Study, model: str) -> Unit:
    pc = study.parameter_chart
    assert pc is not None
    axis = lambda a: {"name": a.name, "min": a.min, "max": a.max}  # noqa: E731
    kwargs = {"model": model, "x": axis(pc.x), "y": axis(pc.y), "L": pc.L, "fixed": _fixed(study)}
    return Unit(chart_curves, kwargs, label=f"parameter chart curves ({model})")


def units_parameter_chart(study: Study, model: str, lam: None = None) -> list[Unit]:
    if has_pivot_torque(model):
        return []
    return [*_row_units(study, model), _curves_unit(study, model)]


def _marks(study: Study) -> list[dict[str, Any]]:
    """The study's top: at each λ of `lambdas` when lam is an axis, else at its own parameters."""
    pc = study.parameter_chart
    assert pc is not None
    base = {**top_keywords(study), **({"lam": pc.lam} if pc.lam is not None else {})}
    lams = study.lambdas if ("lam" in (pc.x.name, pc.y.name) and study.lambdas) else [base.get("lam")]
    marks = []
    for lam in lams:
        if lam is None:
            continue
        at = dict(base, lam=float(lam))
        inside = all(a.min <= at[a.name] <= a.max for a in (pc.x, pc.y))
        if inside:
            marks.append(at)
    return marks


def task_parameter_chart(study: Study, model: str, lam: None, results: Results) -> TaskOutput:
    """The classification regions of the chart's plane, their bounding curves and the study's top marked."""
    pc = study.parameter_chart
    assert pc is not None
    tables: dict[str, list] = {name: [] for name in TABLES}
    if has_pivot_torque(model):
        return TaskOutput(
            tables,
            {},
            [
                f"{model} friction has no rolling precessions (its pivot torque drains Jellett's L): no parameter "
                "chart (its vertical thresholds depend on eps: see tippe_bif.classify)"
            ],
        )
    top = top_keywords(study)
    cells: list[dict[str, Any]] = []
    for unit in _row_units(study, model):
        cells += results[unit]
    tables["parameter_chart"] = [{"model": model, **row} for row in cells]
    curves = results[_curves_unit(study, model)]
    for i, c in enumerate(curves):
        reasons = c["stop_reasons"]
        n = len(c["theta"])
        for k in range(n):
            tables["parameter_chart_loci"].append(
                {
                    "model": model,
                    "curve": c["kind"],
                    "curve_id": i,
                    "note": c["note"],
                    "point": k,
                    **{p: float(c[p][k]) for p in PARAMETERS},
                    "L": finite_or_none(c["L"][k]),
                    "W": finite_or_none(c["W"][k]),
                    "theta": float(c["theta"][k]),
                    "stop_reason": reasons[0] if k == 0 and len(reasons) >= 2 else reasons[-1] if k == n - 1 else "",
                }
            )
        for sp in c["special_points"]:
            tables["parameter_chart_points"].append({"model": model, "curve": c["kind"], "curve_id": i, **sp})
    marks = _marks(study)
    for m in marks:
        tables["parameter_chart_points"].append(
            {"model": model, "curve": "", "curve_id": None, "label": "top", **m, "L": None, "W": None,
             "theta": None, "note": "the study's top"}
        )  # fmt: skip
    regions = sorted({row["region"] for row in cells})
    code = {r: i for i, r in enumerate(regions)}
    grid = np.array([code[row["region"]] for row in cells], dtype=float).reshape(pc.y.n, pc.x.n)
    name = f"parameter_chart/{model}"
    product = {
        "model": model,
        "model_title": model_title(model),
        "top": top,
        "x": {"name": pc.x.name, "values": pc.x.values()},
        "y": {"name": pc.y.name, "values": pc.y.values()},
        "L": pc.L,
        "regions": regions,
        "region_codes": grid.tolist(),
        "curves": [
            {"kind": c["kind"], "note": c["note"], "x": c[pc.x.name], "y": c[pc.y.name],
             "special_points": [{"label": sp["label"], "x": sp[pc.x.name], "y": sp[pc.y.name]}
                                for sp in c["special_points"] if sp["label"] in ("LP", "LP-BP")]}
            for c in curves
        ],
        "marks": [{"x": m[pc.x.name], "y": m[pc.y.name], "lam": m["lam"]} for m in marks],
    }  # fmt: skip
    counts = {r: int((grid == code[r]).sum()) for r in regions}
    notes = ["regions: " + ", ".join(f"{r} ({n} cells)" for r, n in counts.items())]
    if model == "dry":
        notes.append("dry friction shares the viscous classification (the same rolling precessions and sigma)")
    figures = {f"parameter_chart_{model}": FigureSpec("parameter_chart:render_chart", {"product": name})}
    return TaskOutput(tables, figures, notes, {f"{name}.json": product})


def _needs(study: Study) -> tuple[str, str] | None:
    if study.parameter_chart is None:
        return "compute.parameter_chart", "needs 'parameter_chart' {x: {name, min, max}, y: {...}}"
    return None


PARAMETER_CHART = Product(
    "parameter_chart",
    "model",
    task_parameter_chart,
    units_parameter_chart,
    renderers=("parameter_chart",),
    default=lambda study: study.parameter_chart is not None,
    needs=_needs,
    step_control="own",
)
