"""The friction laws side by side at the study's λ values: a grid of phase portraits and one overlay per λ.

Data products: the per-(model, λ) portraits of `tippe_bif.plots.portraits` (``products/portraits/``); the figure
lists name them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from tippe_bif.curve import curves_from_docs
from tippe_bif.defaults import SEED_TOP
from tippe_bif.plots._common import (
    DEFAULT_WINDOW,
    THETA_LABEL,
    TITLE_Y,
    W_LABEL,
    _draw_branches,
    _draw_special_points,
    _finite_runs,
    _get,
    _keep_window,
    _model_color,
    _model_title,
    _params_text,
)
from tippe_bif.plots._layout import EDGE_PAD, fit_grid, fit_single_axes, legend_size, text_size
from tippe_bif.plots.portraits import phase_portrait, portrait_arguments
from tippe_bif.stored import ProductFolder


def comparison_grid(
    portrait_data: Mapping, models: Sequence[str], lams: Sequence[float], *, figsize=None, suptitle=None
) -> Figure:
    """Phase portraits in a grid: a column per model, a row per λ, shared axes and one legend.

    portrait_data[(model, lam)] holds the keyword arguments of `phase_portrait` for that cell (lam may be
    left out; alpha, mu, rho, window, equilibria, boundaries, grid, ...).  A missing cell is left blank.  The
    figure has a fixed layout (`tippe_bif.plots._layout`); the legend takes up to 4 columns, as many as fit.
    """
    models, lams = list(models), list(lams)
    nr, nc = len(lams), len(models)
    fig = Figure(figsize=figsize or (3.2 * nc, 2.6 * nr + 0.7))  # laid out at the end (`fit_grid`)
    axes = fig.subplots(nr, nc, sharex=True, sharey=True, squeeze=False)
    handles: dict[str, object] = {}
    top: dict[str, Any] = {}
    row_labels: list[Any] = []
    for i, lam in enumerate(lams):
        for j, model in enumerate(models):
            ax = axes[i, j]
            kw = dict(portrait_data.get((model, lam), {}) or {})
            if not kw and (model, lam) not in portrait_data:
                ax.text(
                    0.5, 0.5, "not computed", ha="center", va="center", transform=ax.transAxes, fontsize=8, color="0.4"
                )
                ax.set_xlabel(W_LABEL, fontsize=8)
                ax.set_ylabel(THETA_LABEL, fontsize=8)
                continue
            kw.setdefault("lam", lam)
            kw.pop("ax", None)
            kw.pop("model", None)
            # model heads its column and λ labels its row: per-cell titles would repeat both twelve times
            kw.update(legend=False, title=_model_title(model, kw.get("model_title")) if i == 0 else False)
            phase_portrait(ax, model, **kw)
            if j == nc - 1:
                row_labels.append(
                    ax.text(
                        1.04,
                        0.5,
                        f"λ = {kw['lam']:g}",
                        transform=ax.transAxes,
                        rotation=-90,
                        ha="left",
                        va="center",
                        fontsize=9,
                    )
                )
            ax.xaxis.label.set_fontsize(8)
            ax.yaxis.label.set_fontsize(8)
            ax.title.set_fontsize(8)
            for h in getattr(ax, "_tippe_handles", []):
                handles.setdefault(h.get_label(), h)
            top.setdefault("params", {k: kw.get(k, SEED_TOP[k]) for k in ("alpha", "mu", "rho")})
    for ax in axes.flat:
        ax.label_outer()  # shared axes: only the outer labels carry text
    if suptitle is None and "params" in top:
        suptitle = f"slow dynamics of the tippe top ({_params_text(**top['params'])})"
    title = fig.suptitle(suptitle, fontsize=10) if suptitle else None
    legend, ncol = None, 1
    if handles:
        order = [
            "c grows",
            "L = const, slow motion →",
            "direction of (dW, dΘ)",
            "equilibria, stable",
            "equilibria, unstable",
            "U = 0 (rolling)",
            "no-slip curve U = 0",
            "nullcline dW/dτ = 0",
            "nullcline dΘ/dτ = 0",
            "nutation boundary dc/dτ = 0",
        ]
        ranked = sorted(handles, key=lambda lb: order.index(lb) if lb in order else len(order))
        handles = {lb: handles[lb] for lb in ranked}
        # up to 4 columns, as many as fit in the figure's width (a grid of two laws is narrower than 4 entries)
        for ncol in range(min(len(handles), 4), 0, -1):
            legend = fig.legend(
                handles=list(handles.values()),
                loc="lower center",
                ncol=ncol,
                fontsize=8,
                frameon=False,
                borderaxespad=0.0,
            )
            if ncol == 1 or legend_size(legend, ncol)[0] <= fig.get_figwidth() - 2 * EDGE_PAD:
                break
            legend.remove()
    # the row labels are turned by 90 degrees: their height is their thickness
    row_label_thickness = max((text_size(t.get_text(), t.get_fontproperties())[1] for t in row_labels), default=0.0)
    fit_grid(
        fig,
        axes,
        right_text=row_label_thickness,
        right_text_anchor_x=1.04,
        suptitle=title,
        legend=legend,
        legend_ncol=ncol,
    )
    return fig


# ------------------------------------------------------------------------------------------ overlays
# one line style per law for the nutation boundaries (the k-th model drawn gets the k-th), so that the laws stay
# apart in greyscale and where their colours are hard to tell apart
BOUNDARY_DASHES = ("-", (0, (5.0, 2.0)), (0, (1.0, 1.3)), (0, (6.0, 1.5, 1.5, 1.5)))


def overlay_models(
    lam: float,
    data: Mapping[str, Mapping],
    *,
    alpha=None,
    mu=None,
    rho=None,
    window=DEFAULT_WINDOW,
    titles: Mapping[str, str] | None = None,
    ax=None,
    figsize=(6.4, 4.6),
) -> Figure:
    """The models' nutation boundaries (thin) and equilibria (thick; stable solid, unstable dashed) on one axes.

    data[model] = {"equilibria": [branches], "boundaries": [branches]} (either may be missing); titles[model]
    names the law in the legend (default: the model name).  A figure made here (ax=None) gets a fixed layout
    (`tippe_bif.plots._layout`), with the legend beside the axes.
    """
    own_figure = ax is None
    if ax is None:
        fig = Figure(figsize=figsize)  # laid out at the end (`fit_single_axes`): no layout engine
        ax = fig.add_subplot()
    fig = ax.figure
    _keep_window(ax, window)
    model_handles = []
    boundary_handles = []
    eq_models = [m for m, d in data.items() if list(_get(d, "equilibria", ()) or ())]
    for k, (model, d) in enumerate(data.items()):
        color = _model_color(model, k)
        dashes = BOUNDARY_DASHES[k % len(BOUNDARY_DASHES)]  # colour AND line style tell the laws apart
        boundaries = list(_get(d, "boundaries", ()) or ())
        for br in boundaries:
            for _flag, idx in _finite_runs(_get(br, "W"), _get(br, "theta")):
                ax.plot(
                    np.asarray(br.W, float)[idx],
                    np.asarray(br.theta, float)[idx],
                    color=color,
                    lw=1.1,
                    ls=dashes,
                    zorder=3,
                )
        if boundaries:
            title = _model_title(model, (titles or {}).get(model))
            boundary_handles.append(Line2D([], [], color=color, lw=1.1, ls=dashes, label=f"nutation boundary, {title}"))
        _draw_special_points(ax, _get(d, "boundaries", ()), "W", "theta", color=color, skip=("EP",))
        # the rolling equilibria of viscous and dry friction coincide (U = 0 for both): later models are drawn
        # thinner on top of the earlier ones, so that every model stays visible where they overlap
        rank = eq_models.index(model) if model in eq_models else 0
        _draw_branches(
            ax,
            _get(d, "equilibria", ()),
            "W",
            "theta",
            color=color,
            lw=1.8 + 2.2 * (len(eq_models) - 1 - rank),
            zorder=4 + rank,
        )
        model_handles.append(Patch(color=color, label=_model_title(model, (titles or {}).get(model))))
    style_handles = [
        Line2D([], [], color="0.2", lw=1.8, ls="-", label="equilibria, stable"),
        Line2D([], [], color="0.2", lw=1.8, ls=(0, (4.0, 2.5)), label="equilibria, unstable"),
        *boundary_handles,
    ]
    _keep_window(ax, window)
    ax.set_xlabel(W_LABEL)
    ax.set_ylabel(THETA_LABEL)
    extra = _params_text(alpha, mu, rho)
    ax.set_title(f"friction models compared, λ = {lam:g}" + (f"\n({extra})" if extra else ""), fontsize=9, y=TITLE_Y)
    # one legend: laws, then line styles after a blank row
    spacer = Line2D([], [], ls="none", label=" ")
    legend = ax.legend(
        handles=model_handles + [spacer] + style_handles,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        fontsize=7,
        frameon=False,
        borderaxespad=0.0,
    )
    if own_figure:
        fit_single_axes(fig, ax, legend=legend, legend_anchor_x=1.02)
    return fig


def render_grid(products: ProductFolder, *, models: Sequence[str], lams: Sequence[float], cells: Mapping[str, str]):
    """The comparison grid from the stored portraits; cells maps "<model> <λ>" to a portrait product name."""
    data = {}
    for model in models:
        for lam in lams:
            name = cells.get(f"{model} {lam!r}")
            if name is not None:
                data[(model, lam)] = portrait_arguments(products, name)
    return comparison_grid(data, models, lams)


def render_overlay(products: ProductFolder, *, lam: float, portraits: Mapping[str, str]) -> Figure:
    """The models' curves at one λ overlaid, from the stored portraits (portraits: model -> product name)."""
    data: dict[str, Any] = {}
    titles: dict[str, str] = {}
    top: dict[str, float] = {}
    window: tuple[float, ...] = DEFAULT_WINDOW
    for model, name in portraits.items():
        meta = products.json(name)
        data[model] = {
            "equilibria": curves_from_docs(meta["equilibria"]),
            "boundaries": curves_from_docs(meta["boundaries"]),
        }
        titles[model] = meta["model_title"]
        top = meta["top"]
        window = tuple(meta["window"])
    return overlay_models(lam, data, **top, window=window, titles=titles)
