"""Bifurcation diagrams of the rolling family continued in λ at fixed Jellett constant L.

Data product (`tippe_bif.study.products.lambda_continuation`): ``products/lambda_continuation/<model>_L<L>.json``
with the model, its title, L, the λ range, the top and the traced branches (curve documents with ``lam``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from tippe_bif.curve import curves_from_docs
from tippe_bif.plots._common import (
    LAMBDA_LABEL,
    THETA_LABEL,
    W_LABEL,
    _draw_branches,
    _model_color,
    _model_title,
    _params_text,
)
from tippe_bif.stored import ProductFolder


def bifurcation_diagram(
    branches_by_model: Mapping[str, Sequence],
    *,
    L: float,
    lam_range=(0.6, 1.5),
    alpha=None,
    mu=None,
    rho=None,
    titles: Mapping[str, str] | None = None,
    figsize=(6.4, 5.2),
) -> Figure:
    """The rolling family at fixed Jellett constant L: Θ(λ) above, W(λ) below, a colour per model.

    branches_by_model[model] = branches with arrays lam, W, theta, stable and special_points (label, lam, W, theta).
    """
    fig = Figure(figsize=figsize, layout="constrained")
    ax_t, ax_w = fig.subplots(2, 1, sharex=True)
    model_handles = []
    for k, (model, branches) in enumerate(branches_by_model.items()):
        color = _model_color(model, k)
        _draw_branches(ax_t, branches, "lam", "theta", color=color)
        _draw_branches(ax_w, branches, "lam", "W", color=color)
        model_handles.append(Line2D([], [], color=color, lw=1.6, label=_model_title(model, (titles or {}).get(model))))
    window = None
    if alpha is not None and 0 < alpha < 1:
        # where inverted spinning can be stable and upright spinning unstable: 1/(1+α) < λ < 1/(1−α)
        window = (1.0 / (1.0 + alpha), 1.0 / (1.0 - alpha))
    for ax in (ax_t, ax_w):
        ax.set_xlim(*lam_range)
        if window is not None:
            ax.axvspan(*window, color="0.92", lw=0, zorder=0)
        else:
            ax.axvline(1.0, color="0.75", lw=0.6, zorder=0)  # λ = 1: C = A
        ax.margins(y=0.1)  # room for the special-point labels at the top and bottom of the branches
        ax.tick_params(labelsize=8)
    ax_t.set_ylabel(THETA_LABEL)
    ax_w.set_ylabel(W_LABEL)
    ax_w.set_xlabel(LAMBDA_LABEL)
    extra = _params_text(alpha, mu, rho)
    fig.suptitle(f"rolling precessions at Jellett constant L = {L:g}" + (f" ({extra})" if extra else ""), fontsize=10)
    style: list[Any] = [
        Line2D([], [], color="0.2", lw=1.6, ls="-", label="stable"),
        Line2D([], [], color="0.2", lw=1.6, ls=(0, (4.0, 2.5)), label="unstable"),
    ]
    if window is not None and window[0] < lam_range[1] and window[1] > lam_range[0]:
        style.append(
            Patch(facecolor="0.92", edgecolor="none", label=f"inversion window {window[0]:.3g} < λ < {window[1]:.3g}")
        )
    fig.legend(
        handles=model_handles + style,
        loc="outside lower center",
        ncol=len(model_handles) + len(style),
        fontsize=8,
        frameon=False,
    )
    return fig


def render_bifurcation(products: ProductFolder, *, product: str) -> Figure:
    """The bifurcation diagram of one stored (model, L) λ-continuation."""
    meta = products.json(product)
    return bifurcation_diagram(
        {meta["model"]: curves_from_docs(meta["branches"])},
        L=meta["L"],
        lam_range=tuple(meta["lam_range"]),
        titles={meta["model"]: meta["model_title"]},
        **meta["top"],
    )
