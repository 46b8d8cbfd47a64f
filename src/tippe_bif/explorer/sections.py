"""The explorer's sections of the shipped product kinds: each turns stored products into plotly figures (as data).

portraits           phase portraits: law selector, λ slider; rolling precessions (stable solid, unstable dashed,
                    LP/BP/HB labelled), nutation boundaries, growth shading, Jellett levels (or the organising
                    curves of a law that does not conserve L); hover W, Θ, growth rate, L, stability
lambda_continuation the rolling family against λ at each stored L, a colour per law (legend toggles laws)
stability_chart     the (λ, L) chart per law (BP/LP loci, codimension-2 points, vertical thresholds) and the
                    nutation boundaries over the study's dense λ family (slider)
outcome_map         the categorical end-state map per law with hover readouts of each cell and the theory lines
parameter_chart     the classification of tops over two parameters: regions with hover (parameters, region), the
                    bounding curves from the two-parameter continuation, the study's tops marked
boundary_topology   the lobe-tip curves against λ with the topology changes marked, and their table
validation          full against averaged motion, ϑ(τ) and Θ(τ), per law, λ and start

Each builder reads only its products (`ProductFolder`); the styles follow the static figures.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from tippe_bif.curve import Curve, curves_from_docs
from tippe_bif.explorer import Control, Section, section, view_key
from tippe_bif.plots._common import L_LABEL, LAMBDA_LABEL, MODEL_COLORS, THETA_LABEL, TIME_LABEL, W_LABEL
from tippe_bif.plots.outcome_map import AXIS_LABELS, FINAL_COLOURS
from tippe_bif.plots.parameter_chart import REGION_COLORS, curve_style
from tippe_bif.stored import ProductFolder

GROWTH_FILL = "rgba(243,217,164,0.75)"  # the static figures' pale amber (_GROW_FACE)
BOUNDARY_COLOUR = "#7B3294"
CURVE_STYLE = {  # organising curves: colour, dash, legend label (as the static figures)
    "no-slip curve": ("#1B7837", "dot", "no-slip curve U = 0"),
    "nullcline dW=0": ("#0072B2", "dash", "nullcline dW/dτ = 0"),
    "nullcline dTheta=0": ("#D55E00", "dot", "nullcline dΘ/dτ = 0"),
}
SPECIAL_SYMBOLS = {"LP": "square", "BP": "diamond", "HB": "triangle-up", "UZ": "x"}
BASE_LAYOUT: dict[str, Any] = {
    "height": 560,
    "margin": {"l": 70, "r": 20, "t": 50, "b": 60},
    "hovermode": "closest",
    "legend": {"orientation": "h", "y": -0.15},
    "plot_bgcolor": "white",
}
AXIS = {"showline": True, "linecolor": "#444", "mirror": True, "gridcolor": "#eee", "zeroline": False}


def nums(values: Any, digits: int = 7) -> list[float | None]:
    """A JSON list of floats to `digits` significant digits; NaN and inf as null (plotly leaves a gap there)."""
    arr = np.asarray(values, dtype=float).ravel()
    return [float(f"{v:.{digits}g}") if math.isfinite(v) else None for v in arr.tolist()]


def grid(values: Any, digits: int = 5) -> list[list[float | None]]:
    arr = np.asarray(values, dtype=float)
    return [nums(row, digits) for row in arr]


def _axis(title: str, rng: Sequence[float] | None = None) -> dict[str, Any]:
    out = dict(AXIS, title={"text": title})
    if rng is not None:
        out["range"] = [float(rng[0]), float(rng[1])]
    return out


def _colour(model: str, k: int = 0) -> str:
    return MODEL_COLORS.get(model, ("#CC79A7", "#E69F00", "#56B4E9", "#000000")[k % 4])


def _lam_label(lam: float) -> str:
    return f"{lam:g}"


# ------------------------------------------------------------------------------------------------ curves
def branch_traces(
    branches: Iterable[Curve],
    x: str,
    y: str,
    *,
    colour: str,
    name: str,
    group: str,
    extra: Mapping[str, str] | None = None,
    growth: Any = None,
    xaxis: str | None = None,
    yaxis: str | None = None,
    show_legend: bool = True,
) -> list[dict[str, Any]]:
    """Traces of traced branches: stable runs solid, unstable runs dashed (a point at a change belongs to both),
    hover with the point's coordinates, stability and (given a function of the points) its growth rate."""
    traces: list[dict[str, Any]] = []
    first = {True: show_legend, False: show_legend}
    labels = dict({"W": "W", "theta": "Θ", "lam": "λ", "L": "L"}, **(extra or {}))
    for br in branches:
        xs, ys = np.asarray(getattr(br, x), float), np.asarray(getattr(br, y), float)
        stable = np.asarray(br.stable, bool)
        if len(xs) == 0:
            continue
        g = growth(br) if growth is not None else None
        for want in (True, False):
            mask = stable == want
            # extend each run by one point at both ends so that stable and unstable runs join
            keep = (
                mask
                | np.roll(mask, 1) & (np.arange(len(mask)) > 0)
                | np.roll(mask, -1) & (np.arange(len(mask)) < len(mask) - 1)
            )
            if not mask.any():
                continue
            px = np.where(keep, xs, np.nan)
            py = np.where(keep, ys, np.nan)
            rates = nums(g, 4) if g is not None else [None] * len(xs)
            custom = [["stable" if st else "unstable", r] for st, r in zip(stable, rates)]
            hover = f"{labels[x]} %{{x:.5g}}<br>{labels[y]} %{{y:.5g}}<br>%{{customdata[0]}}"
            if g is not None:
                hover += "<br>growth rate (1/c)dc/dτ/ε %{customdata[1]:.3g}"
            trace: dict[str, Any] = {
                "type": "scatter",
                "mode": "lines",
                "x": nums(px),
                "y": nums(py),
                "customdata": custom,
                "line": {"color": colour, "width": 2, "dash": "solid" if want else "dash"},
                "name": f"{name} ({'stable' if want else 'unstable'})",
                "legendgroup": f"{group}-{want}",
                "showlegend": first[want],
                "hovertemplate": hover + f"<extra>{name}</extra>",
            }
            if xaxis:
                trace["xaxis"], trace["yaxis"] = xaxis, yaxis
            traces.append(trace)
            first[want] = False
    return traces


def special_point_traces(
    branches: Iterable[Curve],
    x: str,
    y: str,
    *,
    colour: str,
    group: str,
    xaxis: str | None = None,
    yaxis: str | None = None,
    show_legend: bool = True,
) -> list[dict[str, Any]]:
    """Markers with labels of the special points (LP, BP, HB, UZ; end points EP carry no dynamics: left out)."""
    by_label: dict[str, list[Any]] = {}
    for br in branches:
        for sp in br.special_points:
            if sp.label in SPECIAL_SYMBOLS:
                by_label.setdefault(sp.label, []).append(sp)
    traces = []
    for label, pts in by_label.items():
        xs = [getattr(p, x) for p in pts]
        ys = [getattr(p, y) for p in pts]
        trace: dict[str, Any] = {
            "type": "scatter",
            "mode": "markers+text",
            "x": nums(xs),
            "y": nums(ys),
            "text": [label] * len(pts),
            "textposition": "top right",
            "marker": {
                "symbol": SPECIAL_SYMBOLS[label],
                "size": 9,
                "color": "white",
                "line": {"color": colour, "width": 2},
            },
            "name": label,
            "legendgroup": f"{group}-{label}",
            "showlegend": show_legend,
            "customdata": [[p.W, p.theta, p.lam, p.note] for p in pts],
            "hovertemplate": f"{label}<br>W %{{customdata[0]:.6g}}<br>Θ %{{customdata[1]:.6g}}"
            + ("<br>λ %{customdata[2]:.6g}" if any(p.lam is not None and math.isfinite(p.lam) for p in pts) else "")
            + "<br>%{customdata[3]}<extra></extra>",
        }
        trace["customdata"] = [[_none(v) for v in row[:3]] + [row[3]] for row in trace["customdata"]]
        if xaxis:
            trace["xaxis"], trace["yaxis"] = xaxis, yaxis
        traces.append(trace)
    return traces


def _none(v: Any) -> Any:
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(f"{float(v):.10g}")


def line_traces(
    curves: Iterable[Curve], *, colour: str, name: str, dash: str = "solid", width: float = 1.2, hover: str = ""
) -> list[dict[str, Any]]:
    """Plain curves in (W, Θ), one trace with null between the curves."""
    xs: list[float | None] = []
    ys: list[float | None] = []
    for c in curves:
        xs += nums(c.W) + [None]
        ys += nums(c.theta) + [None]
    if not xs:
        return []
    return [
        {
            "type": "scatter",
            "mode": "lines",
            "x": xs,
            "y": ys,
            "line": {"color": colour, "width": width, "dash": dash},
            "name": name,
            "hovertemplate": f"{hover or name}<br>W %{{x:.5g}}<br>Θ %{{y:.5g}}<extra></extra>",
        }
    ]


# --------------------------------------------------------------------------------------------- portraits
def _interpolator(field: Mapping[str, np.ndarray], key: str):
    from tippe_bif.plots.portraits import _interpolate

    def at(br: Curve) -> np.ndarray:
        pts = np.column_stack((np.asarray(br.W, float), np.asarray(br.theta, float)))
        return _interpolate(field["W"], field["theta"], field[key], pts)

    return at


def portrait_view(meta: Mapping[str, Any], field: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """The plotly figure (data and layout) of one stored phase portrait."""
    W, T = np.asarray(field["W"], float), np.asarray(field["theta"], float)
    c, L = np.asarray(field["c"], float), np.asarray(field["L"], float)
    conserves = bool(meta.get("conserves_jellett", True))
    data: list[dict[str, Any]] = [
        {
            "type": "contour",
            "x": nums(W),
            "y": nums(T),
            "z": grid(c, 4),
            "customdata": grid(L, 5),
            "contours": {"type": "constraint", "operation": "<", "value": 0},
            "fillcolor": GROWTH_FILL,
            "line": {"width": 0},
            "showscale": False,
            "name": "nutation grows (dc/dτ > 0)",
            "hovertemplate": "W %{x:.4g}<br>Θ %{y:.4g}<br>growth rate (1/c)dc/dτ/ε %{z:.3g}"
            "<br>Jellett L %{customdata:.4g}<extra></extra>",
        }
    ]
    if conserves:
        finite = L[np.isfinite(L)]
        if finite.size:
            lo, hi = float(np.percentile(finite, 2)), float(np.percentile(finite, 98))
            data.append(
                {
                    "type": "contour",
                    "x": nums(W),
                    "y": nums(T),
                    "z": grid(L, 5),
                    "contours": {"coloring": "lines", "start": lo, "end": hi, "size": (hi - lo) / 12 or 1.0},
                    "colorscale": [[0, "#9a9a9a"], [1, "#9a9a9a"]],
                    "line": {"width": 0.7},
                    "showscale": False,
                    "hoverinfo": "skip",
                    "name": "Jellett level curves L = const (orbits)",
                    "showlegend": True,
                }
            )
    for kind, (colour, dash, label) in CURVE_STYLE.items():
        curves = [cv for cv in curves_from_docs(meta.get("curves", [])) if cv.kind == kind]
        data += line_traces(curves, colour=colour, name=label, dash=dash, width=1.6)
    boundaries = curves_from_docs(meta.get("boundaries", []))
    data += line_traces(boundaries, colour=BOUNDARY_COLOUR, name="nutation boundary dc/dτ = 0", width=1.2)
    equilibria = curves_from_docs(meta.get("equilibria", []))
    data += branch_traces(
        equilibria,
        "W",
        "theta",
        colour="black",
        name="rolling precession",
        group="eq",
        growth=_interpolator(field, "c"),
    )
    data += special_point_traces(equilibria + boundaries, "W", "theta", colour="black", group="sp")
    window = meta.get("window") or [float(W[0]), float(W[-1]), float(T[0]), float(T[-1])]
    title = f"{meta.get('model_title', meta.get('model'))}, λ = {float(meta['lam']):g}"
    return {
        "data": data,
        "layout": {
            "title": {"text": title},
            "xaxis": _axis(W_LABEL, window[:2]),
            "yaxis": _axis(THETA_LABEL, window[2:4]),
        },
    }


def _models_in_order(models: Iterable[str]) -> list[str]:
    order = list(MODEL_COLORS)
    return sorted(set(models), key=lambda m: (order.index(m) if m in order else len(order), m))


def overlay_view(metas: Sequence[Mapping[str, Any]], lam: float) -> dict[str, Any]:
    """The laws' nutation boundaries and rolling precessions at one λ, a colour per law (legend: a law on/off)."""
    data: list[dict[str, Any]] = []
    window = None
    for k, meta in enumerate(
        sorted(metas, key=lambda m: _models_in_order([x["model"] for x in metas]).index(m["model"]))
    ):
        colour, title = _colour(meta["model"], k), str(meta.get("model_title", meta["model"]))
        window = window or meta.get("window")
        bnd = line_traces(curves_from_docs(meta.get("boundaries", [])), colour=colour, name=f"{title}: boundary",
                          width=1.6, hover=f"{title}: nutation boundary")  # fmt: skip
        for t in bnd:
            t["legendgroup"] = meta["model"]
        data += bnd
        eq = curves_from_docs(meta.get("equilibria", []))
        for t in branch_traces(eq, "W", "theta", colour=colour, name=f"{title}: rolling", group=meta["model"]):
            t["legendgroup"] = meta["model"]
            data.append(t)
    layout: dict[str, Any] = {"title": {"text": f"the laws side by side at λ = {lam:g}"}}
    if window:
        layout["xaxis"], layout["yaxis"] = _axis(W_LABEL, window[:2]), _axis(THETA_LABEL, window[2:4])
    return {"data": data, "layout": layout}


@section("portraits", order=10)
def portraits_section(products: ProductFolder, names: list[str]) -> list[Section]:
    metas = {n: products.json(n) for n in names if (products.root / f"{n}.json").is_file()}
    if not metas:
        return []
    models = _models_in_order(m["model"] for m in metas.values())
    lams = sorted({float(m["lam"]) for m in metas.values()})
    titles = {m["model"]: str(m.get("model_title", m["model"])) for m in metas.values()}
    views = {}
    for name, meta in metas.items():
        views[view_key(meta["model"], float(meta["lam"]))] = portrait_view(meta, products.arrays(name))
    single = Section(
        title="Phase portraits of the slow (W, Θ) dynamics",
        text="Black: rolling precessions (solid stable, dashed unstable; LP fold, BP branch point). Amber: where "
        "the nutation amplitude c grows, bounded by the nutation boundaries (purple). Grey: level curves of "
        "Jellett's L, the orbits of laws that conserve it; for a law that does not, its no-slip curve and "
        "nullclines. Hover anywhere for W, Θ, the growth rate and L; on a curve for its stability.",
        controls=[
            Control("model", "friction law", models, [titles[m] for m in models]),
            Control("lam", "λ", lams, [_lam_label(v) for v in lams], kind="slider"),
        ],
        layout=dict(BASE_LAYOUT),
        views=views,
    )
    out = [single]
    if len(models) > 1:
        by_lam: dict[float, list[Mapping[str, Any]]] = {}
        for meta in metas.values():
            by_lam.setdefault(float(meta["lam"]), []).append(meta)
        out.append(
            Section(
                title="The friction laws side by side",
                text="Nutation boundaries and rolling precessions of every law at one λ, a colour per law: click a "
                "law in the legend to switch it off or on (double-click: that law alone).",
                controls=[Control("lam", "λ", lams, [_lam_label(v) for v in lams], kind="slider")],
                layout=dict(BASE_LAYOUT, height=600),
                views={view_key(lam): overlay_view(group, lam) for lam, group in by_lam.items()},
            )
        )
    return out


# ------------------------------------------------------------------------------------ λ-continuation
@section("lambda_continuation", order=20)
def lambda_continuation_section(products: ProductFolder, names: list[str]) -> Section | None:
    metas = [products.json(n) for n in names]
    if not metas:
        return None
    by_L: dict[float, list[Mapping[str, Any]]] = {}
    for m in metas:
        by_L.setdefault(float(m["L"]), []).append(m)
    views = {}
    for L, group in by_L.items():
        data: list[dict[str, Any]] = []
        lam_range = group[0].get("lam_range", [0.6, 1.5])
        alpha = float(group[0].get("top", {}).get("alpha", float("nan")))
        for k, m in enumerate(
            sorted(group, key=lambda m: _models_in_order([g["model"] for g in group]).index(m["model"]))
        ):
            colour, name = _colour(m["model"], k), str(m.get("model_title", m["model"]))
            branches = curves_from_docs(m["branches"])
            for axis, y, legend in (("y", "theta", True), ("y2", "W", False)):
                data += branch_traces(
                    branches,
                    "lam",
                    y,
                    colour=colour,
                    name=name,
                    group=m["model"],
                    xaxis="x",
                    yaxis=axis,
                    show_legend=legend,
                )
                data += special_point_traces(
                    branches,
                    "lam",
                    y,
                    colour=colour,
                    group=f"{m['model']}-sp",
                    xaxis="x",
                    yaxis=axis,
                    show_legend=legend,
                )
        shapes = []
        if 0 < alpha < 1:
            lo, hi = 1 / (1 + alpha), 1 / (1 - alpha)
            shapes = [
                {
                    "type": "rect",
                    "xref": "x",
                    "yref": "paper",
                    "x0": lo,
                    "x1": hi,
                    "y0": 0,
                    "y1": 1,
                    "fillcolor": "#ebebeb",
                    "line": {"width": 0},
                    "layer": "below",
                }
            ]
        views[view_key(L)] = {
            "data": data,
            "layout": {
                "title": {"text": f"rolling precessions at Jellett constant L = {L:g} (grey: inversion window)"},
                "xaxis": dict(_axis(LAMBDA_LABEL, lam_range), anchor="y2"),
                "yaxis": dict(_axis(THETA_LABEL), domain=[0.54, 1.0], anchor="x"),
                "yaxis2": dict(_axis(W_LABEL), domain=[0.0, 0.46], anchor="x"),
                "shapes": shapes,
            },
        }
    Ls = sorted(by_L)
    return Section(
        title="Rolling precessions against λ at fixed Jellett constant",
        text="Θ(λ) above, W(λ) below; a colour per friction law (click the legend to hide one); solid stable, "
        "dashed unstable; BP where the family meets a vertical state, LP a fold.",
        controls=[Control("L", "Jellett constant L", Ls)],
        layout=dict(BASE_LAYOUT, height=680),
        views=views,
    )


# ------------------------------------------------------------------------------------- stability chart
LOCUS_STYLE = {"BP0": ("#0072B2", "solid"), "BPpi": ("#D55E00", "solid"), "LP": ("black", "dash")}


@section("stability_chart", order=30)
def stability_chart_section(products: ProductFolder, names: list[str]) -> list[Section]:
    charts = {n: products.json(n) for n in names if not n.endswith("_family")}
    families = {n: products.json(n) for n in names if n.endswith("_family")}
    out = []
    if charts:
        models = _models_in_order(m["model"] for m in charts.values())
        titles = {m["model"]: str(m.get("model_title", m["model"])) for m in charts.values()}
        out.append(
            Section(
                title="Stability chart of the rolling family in (λ, L)",
                text="Loci of the branch points on upright (BP0) and inverted (BPpi) spinning and of the fold (LP); "
                "labelled: the codimension-2 points; markers: the vertical states' spin thresholds from the "
                "linearised full equations, as Jellett values.",
                controls=[Control("model", "friction law", models, [titles[m] for m in models])],
                layout=dict(BASE_LAYOUT),
                views={view_key(m["model"]): _chart_view(m) for m in charts.values()},
            )
        )
    if families:
        views = {}
        lams: set[float] = set()
        for fam in families.values():
            window = fam.get("window") or [-5.0, 5.0, 0.05, 3.09]
            for member in fam["family"]:
                lam = float(member["lam"])
                lams.add(lam)
                curves = curves_from_docs(member["boundaries"])
                data = line_traces(curves, colour=BOUNDARY_COLOUR, name="nutation boundary dc/dτ = 0", width=1.6)
                data += special_point_traces(curves, "W", "theta", colour=BOUNDARY_COLOUR, group="sp")
                views[view_key(fam["model"], lam)] = {
                    "data": data,
                    "layout": {
                        "title": {
                            "text": f"{fam.get('model_title', fam['model'])}: nutation boundaries at λ = {lam:g}"
                        },
                        "xaxis": _axis(W_LABEL, window[:2]),
                        "yaxis": _axis(THETA_LABEL, [window[2], window[3] if len(window) > 3 else math.pi]),
                        "showlegend": True,
                    },
                }
        models = _models_in_order(f["model"] for f in families.values())
        titles = {f["model"]: str(f.get("model_title", f["model"])) for f in families.values()}
        lam_list = sorted(lams)
        out.append(
            Section(
                title="Nutation boundaries over the λ family",
                text="The curves dc/dτ = 0 in (W, Θ) at each λ of the study's λ family: move the slider to watch the "
                "region of growing nutation near upright spinning shrink and the lobes near the inverted state open.",
                controls=[
                    Control("model", "friction law", models, [titles[m] for m in models]),
                    Control("lam", "λ", lam_list, [_lam_label(v) for v in lam_list], kind="slider"),
                ],
                layout=dict(BASE_LAYOUT),
                views=views,
            )
        )
    return out


def _chart_view(meta: Mapping[str, Any]) -> dict[str, Any]:
    data: list[dict[str, Any]] = []
    for k, locus in enumerate(meta.get("loci", [])):
        label = str(locus["label"])
        colour, dash = LOCUS_STYLE.get(label, (_colour("", k), "dot"))
        first = all(d.get("name") != label for d in data)
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "x": nums(locus["lam"]),
                "y": nums(locus["L"]),
                "line": {"color": colour, "dash": dash, "width": 1.8},
                "name": label,
                "legendgroup": label,
                "showlegend": first,
                "hovertemplate": f"{label}<br>λ %{{x:.5g}}<br>L %{{y:.5g}}<extra></extra>",
            }
        )
    points = meta.get("points", [])
    if points:
        data.append(
            {
                "type": "scatter",
                "mode": "markers+text",
                "x": nums([p["lam"] for p in points]),
                "y": nums([p["L"] for p in points]),
                "text": [str(p["label"]) for p in points],
                "textposition": "top left",
                "marker": {"symbol": "star", "size": 12, "color": "black"},
                "name": "codimension-2 points",
                "hovertemplate": "%{text}<br>λ %{x:.6g}<br>L %{y:.6g}<extra></extra>",
            }
        )
    th = meta.get("thresholds", [])
    for key, symbol, label in (
        ("L_upright", "circle-open", "upright threshold (full equations)"),
        ("L_inverted", "square-open", "inverted threshold (full equations)"),
    ):
        pts = [(r["lam"], r[key]) for r in th if r.get(key) is not None]
        if pts:
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "x": nums([p[0] for p in pts]),
                    "y": nums([p[1] for p in pts]),
                    "marker": {"symbol": symbol, "size": 6, "color": "#555"},
                    "name": label,
                    "hovertemplate": f"{label}<br>λ %{{x:.5g}}<br>L %{{y:.5g}}<extra></extra>",
                }
            )
    return {
        "data": data,
        "layout": {
            "title": {"text": f"{meta.get('model_title', meta['model'])}: (λ, L) stability chart"},
            "xaxis": _axis(LAMBDA_LABEL, meta.get("lam_range")),
            "yaxis": _axis(L_LABEL),
        },
    }


# ----------------------------------------------------------------------------------------- outcome map
@section("outcome_map", order=40)
def outcome_map_section(products: ProductFolder, names: list[str]) -> Section | None:
    # the maps' JSON products; an adaptive map's ``<label>_fine`` (npz) holds the class of every fine-grid node
    maps = [n for n in names if (products.root / f"{n}.json").exists()]
    metas = {n.split("/", 1)[1]: products.json(n) for n in maps}
    if not metas:
        return None
    views = {
        label: _outcome_view(m, products.arrays(m["fine"]) if m.get("fine") else None) for label, m in metas.items()
    }
    order = _models_in_order(m["model"] for m in metas.values())
    labels = sorted(metas, key=lambda k: (order.index(metas[k]["model"]), k))
    return Section(
        title="Where the full top ends: outcome maps",
        text="Each cell is one full Newton–Euler run. Colour: the end state (or the furthest state reached, for a "
        "law whose tops fall back); ×: the averaged theory disagrees; ○: the run had not settled. Hover a cell "
        "for its final state, θ_final, t½ and the theory's forecast.",
        controls=[Control("map", "map", labels, [str(metas[k].get("title", k)) for k in labels])],
        layout=dict(BASE_LAYOUT),
        views=views,
    )


def _outcome_view(meta: Mapping[str, Any], fine: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One map: its cells (an adaptive map: the classes of its whole fine grid, with the computed cells' readouts)."""
    rows = meta["rows"]
    xn, yn = meta["x"]["name"], meta["y"]["name"]
    colour_by = meta.get("colour_by", "final")
    order = list(FINAL_COLOURS)
    if fine is not None:  # classes indexed as FINALS (upright, tilted, inverted), the order of FINAL_COLOURS
        xs = [float(v) for v in fine["x"]]
        ys = [float(v) for v in fine["y"]]
        z: list[list[float | None]] = [[float(c) for c in row] for row in fine["classes"]]
    else:
        xs = sorted({float(r[xn]) for r in rows})
        ys = sorted({float(r[yn]) for r in rows})
        z = [[None] * len(xs) for _ in ys]
    custom: list[list[Any]] = [[None] * len(xs) for _ in ys]
    for r in rows:
        i, j = _nearest(ys, float(r[yn])), _nearest(xs, float(r[xn]))
        z[i][j] = order.index(r[colour_by])
        t_half = r.get("t_half")
        custom[i][j] = [
            r["final"],
            _fmt(r.get("theta_final")),
            "never" if t_half is None else _fmt(t_half),
            str(r.get("predicted_with_sticking" if meta.get("coulomb_limit") else "predicted_final", "")),
            "yes" if r.get("agrees_with_sticking" if meta.get("coulomb_limit") else "agrees") else "no",
            str(r.get("stop_reason", "")),
            r.get("max_class", ""),
        ]
    n = len(order)
    scale = []
    for k, name in enumerate(order):
        scale += [[k / n, FINAL_COLOURS[name]], [(k + 1) / n, FINAL_COLOURS[name]]]
    ax, ay = AXIS_LABELS.get(xn, xn), AXIS_LABELS.get(yn, yn)
    data: list[dict[str, Any]] = [
        {
            "type": "heatmap",
            "x": nums(xs),
            "y": nums(ys),
            "z": z,
            "zmin": -0.5,
            "zmax": n - 0.5,
            "colorscale": scale,
            "customdata": custom,
            "colorbar": {"tickvals": list(range(n)), "ticktext": order, "title": {"text": colour_by}},
            "name": "cells",
            "hovertemplate": f"{ax} %{{x:.4g}}<br>{ay} %{{y:.4g}}<br>final state %{{customdata[0]}}"
            "<br>θ_final %{customdata[1]}<br>t½ %{customdata[2]}<br>furthest reached %{customdata[6]}"
            "<br>theory says %{customdata[3]} (agrees: %{customdata[4]})<br>stop: %{customdata[5]}<extra></extra>",
        }
    ]
    agree_key = "agrees_with_sticking" if meta.get("coulomb_limit") else "agrees"
    for test, symbol, label in (
        (lambda r: not r.get(agree_key, True), "x-thin-open", "theory disagrees"),
        (lambda r: not r.get("settled", True), "circle-open", "not settled"),
    ):
        bad = [r for r in rows if test(r)]
        if bad:
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "x": nums([r[xn] for r in bad]),
                    "y": nums([r[yn] for r in bad]),
                    "marker": {"symbol": symbol, "size": 11, "color": "black", "line": {"width": 2}},
                    "name": label,
                    "hoverinfo": "skip",
                }
            )
    lines = meta.get("lines", {}) or {}
    styles = {
        "upright_threshold": ("black", "solid", "upright threshold n0 (unstable above)"),
        "inverted_threshold": ("#7B3294", "dash", "launch spin that leaves the inverted state stable"),
    }
    for key, (colour, dash, label) in styles.items():
        line = lines.get(key)
        if line and xn == "lam" and yn == "spin":
            data.append(
                {
                    "type": "scatter",
                    "mode": "lines",
                    "x": nums(line["x"]),
                    "y": nums(line["y"]),
                    "line": {"color": colour, "dash": dash, "width": 1.6},
                    "name": label,
                    "hovertemplate": f"{label}<br>λ %{{x:.4g}}<br>n %{{y:.4g}}<extra></extra>",
                }
            )
    dx = (xs[-1] - xs[0]) / max(len(xs) - 1, 1) / 2 if len(xs) > 1 else 0.5
    dy = (ys[-1] - ys[0]) / max(len(ys) - 1, 1) / 2 if len(ys) > 1 else 0.5
    return {
        "data": data,
        "layout": {
            "title": {"text": str(meta.get("title", meta.get("model", "")))},
            "xaxis": _axis(ax, [xs[0] - dx, xs[-1] + dx]),
            "yaxis": _axis(ay, [ys[0] - dy, ys[-1] + dy]),
        },
    }


# ------------------------------------------------------------------------------------- parameter chart
PLOTLY_DASH = {"-": "solid", "--": "dash", "-.": "dashdot", ":": "dot"}


@section("parameter_chart", order=45)
def parameter_chart_section(products: ProductFolder, names: list[str]) -> Section | None:
    metas = {n.split("/", 1)[1]: products.json(n) for n in names if (products.root / f"{n}.json").exists()}
    if not metas:
        return None
    labels = sorted(metas)
    return Section(
        title="Which tops invert: the parameter chart",
        text="Each node is one top, classified by the analyser (Ueda group I: cannot invert, II: inverts above a "
        "spin threshold, III: ends hanging at an angle; and the stability of its tilted rolling precessions). "
        "The curves are the two-parameter continuation of the special points; hover for a node's region.",
        controls=[Control("chart", "law", labels, [str(metas[k].get("model_title", k)) for k in labels])],
        layout=dict(BASE_LAYOUT),
        views={label: _chart_plane_view(metas[label]) for label in labels},
    )


def _chart_plane_view(meta: Mapping[str, Any]) -> dict[str, Any]:
    xs, ys = meta["x"]["values"], meta["y"]["values"]
    xn, yn = meta["x"]["name"], meta["y"]["name"]
    regions = list(meta["regions"])
    n = max(len(regions), 1)
    scale: list[list[Any]] = []
    for k, r in enumerate(regions):
        colour = REGION_COLORS.get(r, "#DDDDDD")
        scale += [[k / n, colour], [(k + 1) / n, colour]]
    codes = np.asarray(meta["region_codes"], dtype=float)
    names = [[regions[int(c)] if math.isfinite(c) else "" for c in row] for row in codes]
    ax, ay = AXIS_LABELS.get(xn, xn), AXIS_LABELS.get(yn, yn)
    data: list[dict[str, Any]] = [
        {
            "type": "heatmap",
            "x": nums(xs),
            "y": nums(ys),
            "z": grid(codes),
            "zmin": -0.5,
            "zmax": n - 0.5,
            "colorscale": scale,
            "showscale": False,
            "customdata": names,
            "name": "tops",
            "hovertemplate": f"{xn} %{{x:.4g}}<br>{yn} %{{y:.4g}}<br>%{{customdata}}<extra></extra>",
        }
    ]
    for curve in meta.get("curves", []):
        _, (colour, dash, width, label) = curve_style(curve)
        data.append(
            {
                "type": "scatter",
                "mode": "lines",
                "x": nums(curve["x"]),
                "y": nums(curve["y"]),
                "line": {"color": colour, "dash": PLOTLY_DASH.get(dash, "solid"), "width": width + 0.4},
                "name": label,
                "legendgroup": label,
                "hovertemplate": f"{curve['kind']}<br>{xn} %{{x:.5g}}<br>{yn} %{{y:.5g}}<extra></extra>",
            }
        )
    marks = meta.get("marks", [])
    if marks:
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": nums([m["x"] for m in marks]),
                "y": nums([m["y"] for m in marks]),
                "marker": {"symbol": "star", "size": 12, "color": "black"},
                "name": "the study's tops",
                "hovertemplate": f"study top<br>{xn} %{{x:.4g}}<br>{yn} %{{y:.4g}}<extra></extra>",
            }
        )
    return {
        "data": data,
        "layout": {
            "title": {"text": f"{meta.get('model_title', meta.get('model', ''))}: classification of tops"},
            "xaxis": _axis(ax, [xs[0], xs[-1]]),
            "yaxis": _axis(ay, [ys[0], ys[-1]]),
        },
    }


def _nearest(values: list[float], v: float) -> int:
    """The index of the grid value nearest to v (a cell's coordinate on its map's axis)."""
    return min(range(len(values)), key=lambda k: abs(values[k] - v))


def _fmt(v: Any) -> str:
    return "" if v is None else f"{float(v):.4g}"


# ------------------------------------------------------------------------------------ boundary topology
@section("boundary_topology", order=50)
def boundary_topology_section(products: ProductFolder, names: list[str]) -> Section | None:
    metas = [products.json(n) for n in names]
    if not metas:
        return None
    views = {}
    rows = []
    for m in metas:
        data: list[dict[str, Any]] = []
        xs: list[float | None] = []
        ys: list[float | None] = []
        ws: list[float | None] = []
        for tip in m.get("tip_curves", []):
            xs += nums(tip["lam"]) + [None]
            ys += nums(tip["theta"]) + [None]
            ws += nums(tip["W"]) + [None]
        if xs:
            data.append(
                {
                    "type": "scatter",
                    "mode": "lines",
                    "x": xs,
                    "y": ys,
                    "customdata": ws,
                    "line": {"color": BOUNDARY_COLOUR, "width": 1.6},
                    "name": "lobe tips {g = 0, ∂g/∂W = 0}",
                    "hovertemplate": "λ %{x:.6g}<br>Θ %{y:.5g}<br>W %{customdata:.5g}<extra></extra>",
                }
            )
        tr = m.get("transitions", [])
        if tr:
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers+text",
                    "x": nums([t["lam"] for t in tr]),
                    "y": nums([t["theta"] for t in tr]),
                    "text": [str(t.get("kind", "")) for t in tr],
                    "textposition": "top center",
                    "customdata": nums([t["W"] for t in tr], 8),
                    "marker": {"symbol": "x", "size": 10, "color": "black"},
                    "name": "topology changes (g = ∇g = 0)",
                    "hovertemplate": "%{text}<br>λ %{x:.8g}<br>Θ %{y:.6g}<br>W %{customdata:.6g}<extra></extra>",
                }
            )
        for t in tr:
            rows.append(
                [
                    m.get("model_title", m["model"]),
                    _fmt(t["lam"]),
                    _fmt(t["W"]),
                    _fmt(t["theta"]),
                    str(t.get("kind", "")),
                    f"{float(t.get('residual', float('nan'))):.1e}",
                ]
            )
        views[view_key(m["model"])] = {
            "data": data,
            "layout": {
                "title": {"text": f"{m.get('model_title', m['model'])}: where the nutation boundaries change topology"},
                "xaxis": _axis(LAMBDA_LABEL, m.get("lam_range")),
                "yaxis": _axis(THETA_LABEL),
            },
        }
    models = _models_in_order(m["model"] for m in metas)
    titles = {m["model"]: str(m.get("model_title", m["model"])) for m in metas}
    return Section(
        title="Topology changes of the nutation boundaries in λ",
        text="The lobe tips traced in (W, Θ, λ), shown as Θ against λ (hover for W); ×: the λ where a boundary "
        "changes topology.",
        controls=[Control("model", "friction law", models, [titles[m] for m in models])],
        layout=dict(BASE_LAYOUT),
        views=views,
        table={"columns": ["law", "λ", "W", "Θ", "kind", "residual"], "rows": rows},
    )


# ------------------------------------------------------------------------------------------- validation
MAX_SERIES_POINTS = 1500  # per curve: the page stays small; the full series are in the product


def _thin(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    step = max(1, int(math.ceil(len(t) / MAX_SERIES_POINTS)))
    return t[::step], y[::step]


@section("validation", order=60)
def validation_section(products: ProductFolder, names: list[str]) -> Section | None:
    metas = {n: products.json(n) for n in names if (products.root / f"{n}.json").is_file()}
    if not metas:
        return None
    views = {}
    keys = []
    starts = 0
    for name, meta in metas.items():
        arrays = products.arrays(name)
        run = view_key(meta["model"], float(meta["lam"]))
        keys.append((meta["model"], float(meta["lam"]), str(meta.get("model_title", meta["model"]))))
        for s in range(int(meta.get("starts", 0))):
            starts = max(starts, s + 1)
            data = []
            for key_t, key_y, label, colour, dash in (
                ("t_raw", "theta_raw", "full motion ϑ(τ)", "#999999", "solid"),
                ("t_full", "theta_full", "full motion, per nutation period", "black", "solid"),
                ("t_avg", "theta_avg", "averaged Θ(τ), first order", "#0072B2", "dash"),
                ("t_avg", "theta_avg2", "averaged Θ(τ), second order", "#D55E00", "dot"),
            ):
                t, y = arrays.get(f"s{s}_{key_t}"), arrays.get(f"s{s}_{key_y}")
                if t is None or y is None or len(t) == 0:
                    continue
                tt, yy = _thin(np.asarray(t, float), np.asarray(y, float))
                data.append(
                    {
                        "type": "scatter",
                        "mode": "lines",
                        "x": nums(tt, 6),
                        "y": nums(yy, 6),
                        "line": {"color": colour, "dash": dash, "width": 1.0 if key_t == "t_raw" else 1.8},
                        "name": label,
                        "hovertemplate": f"{label}<br>τ %{{x:.5g}}<br>angle %{{y:.4g}}<extra></extra>",
                    }
                )
            stops = meta.get("stops", [])
            stop = stops[s] if s < len(stops) else {}
            views[f"{run}|{s}"] = {
                "data": data,
                "layout": {
                    "title": {
                        "text": f"{meta.get('model_title', meta['model'])}, λ = {float(meta['lam']):g}, start "
                        f"{s + 1}: full {stop.get('full', '')}, averaged {stop.get('averaged', '')}"
                    },
                    "xaxis": _axis(TIME_LABEL),
                    "yaxis": _axis(THETA_LABEL),
                },
            }
    runs = sorted(set(keys), key=lambda k: (_models_in_order([x[0] for x in keys]).index(k[0]), k[1]))
    return Section(
        title="Full motion against the averaged one",
        text="The nutation angle of the full Newton–Euler motion (grey: as computed, thinned to "
        f"{MAX_SERIES_POINTS} points; black: per nutation period) and the averaged Θ(τ) of first and second order.",
        controls=[
            Control(
                "run",
                "law and λ",
                [view_key(m, lam) for m, lam, _ in runs],
                [f"{t}, λ = {lam:g}" for _, lam, t in runs],
            ),
            Control("start", "start", list(range(starts)), [str(s + 1) for s in range(starts)]),
        ],
        layout=dict(BASE_LAYOUT),
        views=views,
    )
