"""The outcome map: the full motion's end states as a categorical map, with the averaged theory drawn on it.

Data product (`tippe_bif.study.products.outcome_map`): ``products/outcome_map/<label>.json`` with the rows of
``outcome_map.csv`` for one law (``rows``), the axes ``x``, ``y`` ({name, min, max, n}), ``lines`` (closed-form
theory lines: ``upright_threshold`` and ``inverted_threshold`` as {x, y} lists, ``window``: λ values),
``coulomb_limit`` (dry at δ <= 1e-4: the sticking criterion applies), ``colour_by`` (``final``, or ``max_class``
for a law with pivot torque, whose tops fall back once their spin is drained) and ``agreement``; an adaptive map
also has ``refine`` (levels, cells computed, fine-grid size) and ``fine``, the name of the ``.npz`` product with
the class of every fine-grid node (``classes``, ``x``, ``y``), which is what the map's colours show.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from tippe_bif.stored import ProductFolder

FINAL_COLOURS = {"upright": "#9ecae1", "tilted": "#fdd49e", "inverted": "#a1d99b"}
AXIS_LABELS = {
    "lam": "λ = C/A",
    "spin": "launch spin n",
    "tilt": "launch tilt (rad)",
    "eps": "ε",
    "alpha": "α",
    "spin_rpm": "launch spin (rpm)",
    "tilt_deg": "launch tilt (degrees)",
}
LINE_STYLES = {
    "upright_threshold": ("k", "-", "upright threshold n0 (unstable above)"),
    "inverted_threshold": ("tab:purple", "--", "launch spin that leaves the inverted state stable"),
    # on an (alpha, lam) map: the parameter chart's curves (tippe_bif.study.products.parameter_chart.chart_lines)
    "group_border_upright": ("k", "-", "group border λ = 1/(1-α): upright stable at every spin above"),
    "group_border_inverted": ("k", "--", "group border λ = 1/(1+α): inverted never stable below"),
    "lp_bp_upright": ("#7A1F5C", "-", "LP-BP on upright: the rolling family folds above"),
    "lp_bp_inverted": ("#7A1F5C", ":", "LP-BP on inverted (small α)"),
}


def _edges(v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def outcome_map(
    rows: Sequence[Mapping[str, Any]],
    x_name: str,
    y_name: str,
    *,
    title: str,
    lines: Mapping[str, Any] | None = None,
    coulomb_limit: bool = False,
    colour_by: str = "final",
    fine: Mapping[str, np.ndarray] | None = None,
) -> Figure:
    """Categorical map of `colour_by` ("final", or "max_class": the furthest class reached) over (x_name, y_name);
    × where `agrees` is false, ○ where the run had not settled; the theory `lines`; for the dry law in the Coulomb
    limit the curve stick_ratio_slide = 1.  fine: the classes on the fine grid of an adaptive map ({classes, x, y},
    classes indices into FINAL_COLOURS); drawn instead of the cells' own rectangles, the rows then only mark."""
    lines = lines or {}
    xs = np.array(sorted({float(r[x_name]) for r in rows}))
    ys = np.array(sorted({float(r[y_name]) for r in rows}))
    order = list(FINAL_COLOURS)
    chi_of = {}
    for r in rows:
        if r.get("model") == "dry":
            value = r.get("stick_ratio_slide")
            # the slide did not end: far outside the cone
            chi_of[(float(r[x_name]), float(r[y_name]))] = float(value) if value is not None else 10.0
    if fine is not None:
        xs, ys = np.asarray(fine["x"], dtype=float), np.asarray(fine["y"], dtype=float)
        grid = np.asarray(fine["classes"], dtype=float)
    else:
        grid = np.full((len(ys), len(xs)), np.nan)
        for r in rows:
            i, j = int(np.searchsorted(ys, float(r[y_name]))), int(np.searchsorted(xs, float(r[x_name])))
            grid[i, j] = order.index(r[colour_by])
    fig = Figure(figsize=(6.4, 6.4), layout="constrained")
    ax = fig.add_subplot()
    x_edges, y_edges = _edges(xs), _edges(ys)
    many = len(rows) > 400  # a large (adaptive) map: small markers
    ax.pcolormesh(
        x_edges,
        y_edges,
        grid,
        cmap=ListedColormap(list(FINAL_COLOURS.values())),
        vmin=-0.5,
        vmax=2.5,
        shading="flat",
        rasterized=True,
    )
    what = "full motion" if colour_by == "final" else "furthest reached"
    handles: list[Any] = [Patch(color=c, label=f"{what}: {k}") for k, c in FINAL_COLOURS.items()]
    bad = [r for r in rows if not r["agrees"]]
    if bad:
        ax.plot(
            [r[x_name] for r in bad], [r[y_name] for r in bad], "kx", ms=2.5 if many else 6, mew=0.6 if many else 1.2
        )
        handles.append(Line2D([], [], ls="none", marker="x", color="k", label="sliding theory disagrees"))
    unsettled = [r for r in rows if not r["settled"]]
    if unsettled:
        ax.plot(
            [r[x_name] for r in unsettled],
            [r[y_name] for r in unsettled],
            "o",
            mfc="none",
            mec="0.3",
            ms=3.5 if many else 9,
            mew=0.5 if many else 1.0,
        )
        handles.append(Line2D([], [], ls="none", marker="o", mfc="none", mec="0.3", label="not settled by t_max"))
    for key, (colour, ls, text) in LINE_STYLES.items():
        if key in lines and lines[key]["x"]:
            ax.plot(lines[key]["x"], lines[key]["y"], color=colour, ls=ls, lw=1.4)
            handles.append(Line2D([], [], color=colour, ls=ls, label=text))
    for lam_edge in lines.get("window", []):
        ax.axvline(lam_edge, color="0.35", ls=":", lw=1.2)
    if lines.get("window"):
        handles.append(Line2D([], [], color="0.35", ls=":", label="inversion window 1/(1±α)"))
    chi = np.array(list(chi_of.values()))
    if coulomb_limit and len(xs) > 1 and len(ys) > 1 and chi.size > 3 and chi.min() < 1 < chi.max():
        if fine is None:  # the full grid: chi at every node
            chi_grid = np.full((len(ys), len(xs)), np.nan)
            for (xv, yv), value in chi_of.items():
                chi_grid[int(np.searchsorted(ys, yv)), int(np.searchsorted(xs, xv))] = value
            ax.contour(xs, ys, chi_grid, levels=[1.0], colors="tab:red", linewidths=1.6)
        else:  # the computed cells of an adaptive map: scattered points, contoured on their triangulation
            points = np.array(list(chi_of))
            ax.tricontour(points[:, 0], points[:, 1], chi, levels=[1.0], colors="tab:red", linewidths=1.6)
        handles.append(Line2D([], [], color="tab:red", label="stick ratio after the slide χ = 1 (slip dies below)"))
    elif coulomb_limit and np.isfinite(chi).any() and np.nanmax(chi) < 1:  # the curve χ = 1 lies outside the map
        label = f"stick ratio after the slide χ ≤ {np.nanmax(chi):.2g} < 1 in every cell: the slip dies"
        handles.append(Line2D([], [], color="tab:red", label=label))
    ax.set_xlim(float(x_edges[0]), float(x_edges[-1]))
    ax.set_ylim(float(y_edges[0]), float(y_edges[-1]))
    ax.set_xlabel(AXIS_LABELS[x_name])
    ax.set_ylabel(AXIS_LABELS[y_name])
    frac = np.mean([bool(r["agrees"]) for r in rows])
    extra = ""
    if coulomb_limit:
        extra = f", with the sticking criterion {np.mean([bool(r['agrees_with_sticking']) for r in rows]):.0%}"
    ax.set_title(f"{title}\nsliding theory agrees in {frac:.0%} of {len(rows)} cells{extra}", fontsize=10)
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    return fig


def render_outcome_map(products: ProductFolder, *, product: str) -> Figure:
    data = products.json(product)
    return outcome_map(
        data["rows"],
        data["x"]["name"],
        data["y"]["name"],
        title=data["title"],
        lines=data["lines"],
        coulomb_limit=bool(data["coulomb_limit"]),
        colour_by=data.get("colour_by", "final"),
        fine=products.arrays(data["fine"]) if data.get("fine") else None,
    )
