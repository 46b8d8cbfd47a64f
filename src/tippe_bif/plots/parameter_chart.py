"""The parameter chart: classification regions of tops in a plane of two parameters, with their bounding curves.

Drawn from the stored product ``products/parameter_chart/<model>.json`` only (written by
`tippe_bif.study.products.parameter_chart`): {model, model_title, top, x: {name, values}, y: {name, values}, L,
regions (labels), region_codes (y.n rows of x.n codes into regions), curves: [{kind, note, x, y, special_points}],
marks: [{x, y, lam}]}.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from tippe_bif.plots._common import LAMBDA_LABEL, TITLE_Y
from tippe_bif.stored import ProductFolder

AXIS_LABELS = {"lam": LAMBDA_LABEL, "alpha": "α = a/R", "mu": "μ = mR²/A", "rho": "ρ = σ/R"}
# pale fills (Okabe-Ito tints): group I blue, II amber, III green; the tilted family darkens them
REGION_COLORS = {
    "I, all stable": "#D6E9F5",
    "I, one fold": "#A9CFE8",
    "I, all unstable": "#7FB5DA",
    "II, all stable": "#FBE3B8",
    "II, one fold": "#F5C77E",
    "II, all unstable": "#EBA84A",
    "III, all stable": "#CDEBDD",
    "III, one fold": "#9ED5BC",
    "III, all unstable": "#6FBF9B",
}
CURVE_STYLES = {  # (kind, note prefix) -> colour, line style, width, legend text
    "BP0 L ->": ("black", "-", 1.6, "group border: upright stable at every spin beyond (λ = 1/(1-α))"),
    "BPpi L ->": ("black", "--", 1.6, "group border: inverted stable at some spin beyond (λ = 1/(1+α))"),
    "LP-BP upright": ("#7A1F5C", "-", 1.3, "LP-BP on upright: the fold is born"),
    "LP-BP inverted": ("#7A1F5C", ":", 1.6, "LP-BP on inverted: the fold leaves / returns"),
    "BP0": ("#0072B2", "-.", 1.0, "BP0 at the chart's L"),
    "BPpi": ("#D55E00", "-.", 1.0, "BPpi at the chart's L"),
    "LP": ("#009E73", "-.", 1.0, "LP at the chart's L"),
}


def curve_style(curve):
    """(key, (colour, line style, width, legend text)) of a chart curve, by its kind and note."""
    key = f"{curve['kind']} {curve['note']}"
    for prefix, style in CURVE_STYLES.items():
        if key.startswith(prefix):
            return prefix, style
    return curve["kind"], CURVE_STYLES.get(curve["kind"], ("grey", "-", 1.0, curve["kind"]))


def parameter_chart(meta) -> Figure:
    x = np.asarray(meta["x"]["values"], float)
    y = np.asarray(meta["y"]["values"], float)
    codes = np.asarray(meta["region_codes"], float)
    regions = list(meta["regions"])
    fig = Figure(figsize=(7.6, 5.6), layout="constrained")
    ax = fig.add_subplot()
    from matplotlib.colors import BoundaryNorm, ListedColormap

    cmap = ListedColormap([REGION_COLORS.get(r, "#DDDDDD") for r in regions])
    norm = BoundaryNorm(np.arange(len(regions) + 1) - 0.5, len(regions))
    ax.pcolormesh(x, y, codes, cmap=cmap, norm=norm, shading="nearest", rasterized=True)
    for i, r in enumerate(regions):  # the label at the region's cell nearest its centroid
        iy, ix = np.nonzero(codes == i)
        if len(ix) < 4:
            continue
        cx, cy = x[ix].mean(), y[iy].mean()
        k = int(np.argmin((x[ix] - cx) ** 2 / np.ptp(x) ** 2 + (y[iy] - cy) ** 2 / np.ptp(y) ** 2))
        ax.text(x[ix[k]], y[iy[k]], r, ha="center", va="center", fontsize=8, color="#333333")
    handles: list = []
    seen: set = set()
    for c in meta["curves"]:
        cx, cy = np.asarray(c["x"], float), np.asarray(c["y"], float)
        key, (color, ls, lw, text) = curve_style(c)
        ax.plot(cx, cy, color=color, ls=ls, lw=lw)
        for sp in c["special_points"]:
            ax.plot(sp["x"], sp["y"], ls="none", marker="s" if sp["label"] == "LP" else "o", ms=4, mfc="white",
                    mec=color)  # fmt: skip
        if key not in seen:
            seen.add(key)
            handles.append(Line2D([], [], color=color, ls=ls, lw=lw, label=text))
    for m in meta["marks"]:
        ax.plot(m["x"], m["y"], ls="none", marker="*", ms=11, mfc="white", mec="black")
        ax.annotate(f"λ = {m['lam']:g}", (m["x"], m["y"]), xytext=(5, 4), textcoords="offset points", fontsize=8)
    if meta["marks"]:
        handles.append(Line2D([], [], ls="none", marker="*", ms=10, mfc="white", mec="black", label="the study's top"))
    handles += [Patch(color=REGION_COLORS.get(r, "#DDDDDD"), label=r) for r in regions]
    ax.set_xlim(x.min(), x.max())
    ax.set_ylim(y.min(), y.max())
    ax.set_xlabel(AXIS_LABELS.get(meta["x"]["name"], meta["x"]["name"]))
    ax.set_ylabel(AXIS_LABELS.get(meta["y"]["name"], meta["y"]["name"]))
    top = meta["top"]
    fixed = ", ".join(f"{AXIS_LABELS[k].split(' ')[0]} = {v:g}" for k, v in top.items() if k not in (
        meta["x"]["name"], meta["y"]["name"]))  # fmt: skip
    L_txt = f"; loci at L = {meta['L']:g}" if meta.get("L") is not None else ""
    ax.set_title(
        f"Which tops invert: Ueda group, tilted rolling family\n({meta['model_title']} and dry friction; {fixed}{L_txt})",
        fontsize=10,
        y=TITLE_Y,
    )
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return fig


def render_chart(products: ProductFolder, *, product: str) -> Figure:
    """The parameter chart of one model from its stored product."""
    return parameter_chart(products.json(product))
