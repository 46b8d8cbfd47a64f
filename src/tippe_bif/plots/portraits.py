"""Phase portraits of the slow (W, Θ) dynamics at one (model, λ): the figure and its renderer.

Data product (written by `tippe_bif.study.products.portraits`), per (model, λ), under ``products/portraits/``:
``<model>_lam<λ>.json`` (parameters, the model's title, whether Jellett's L is conserved, the traced curves:
equilibria, nutation boundaries, organising curves) and ``<model>_lam<λ>.npz`` (the averaged field on the
study's grid: 1-D ``W``, ``theta``; 2-D ``c``, ``L``, ``U``, ``dW``, ``dtheta`` of shape (nΘ, nW), float32).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from tippe_bif.curve import curves_from_docs
from tippe_bif.defaults import SEED_TOP
from tippe_bif.plots._common import (
    _CURVE_STYLE,
    _GROW_FACE,
    _GROW_HATCH,
    THETA_LABEL,
    TITLE_Y,
    W_LABEL,
    _arrow_points_along,
    _contour_lines,
    _draw_branches,
    _draw_special_points,
    _finite_runs,
    _get,
    _keep_window,
    _model_title,
    _params_text,
    _quiver_unit,
    _straddles_singularity,
    _unit_axes_direction,
    special_point_handles,
)
from tippe_bif.plots._layout import fit_single_axes
from tippe_bif.stored import ProductFolder

FIELD_KEYS = ("W", "theta", "c", "L", "U", "dW", "dtheta")


def _interpolate(W: np.ndarray, T: np.ndarray, Z: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of the grid values Z (nΘ, nW) at the points (N, 2); NaN outside or next to NaN."""
    from scipy.interpolate import RegularGridInterpolator

    interp = RegularGridInterpolator((T, W), np.asarray(Z, float), bounds_error=False, fill_value=np.nan)
    return interp(np.column_stack((pts[:, 1], pts[:, 0])))


def phase_portrait(
    ax=None,
    model="viscous",
    *,
    field: Mapping[str, Any],
    lam,
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    window=None,
    equilibria=(),
    boundaries=(),
    curves=(),
    conserves_jellett: bool | None = None,
    model_title: str | None = None,
    flow="auto",
    rolling_curve=None,
    jellett_levels=12,
    title=True,
    legend=True,
    figsize=(6.4, 4.6),
) -> Figure:
    """The slow (W, Θ) dynamics of one model at one λ.

    ax           an Axes to draw into, or None for a new Figure
    model        "viscous", "dry" or "contensou" (names the figure; the physics comes in `field`)
    field        the averaged field sampled on a grid: 1-D "W" (nW), "theta" (nΘ); 2-D (nΘ, nW) "c" (nutation
                 rate), "L" (Jellett's integral), "U" (slip), "dW", "dtheta" (slow rates); see the module docstring
    window       (W_min, W_max, theta_min, theta_max); default: the extent of the field grid
    equilibria   branch objects (W, theta, stable, special_points) of the slow flow's equilibria
    boundaries   branch objects of the nutation boundaries (dc/dτ = 0), drawn thin
    curves       other traced curves (objects with kind, W, theta): "no-slip curve", "nullcline dW=0",
                 "nullcline dTheta=0" (the organising curves of a law without equilibria), drawn thin
    conserves_jellett  whether L is a first integral of this law (decides flow="auto"; required for "jellett")
    model_title  the law's title for the figure title (default: the model name)
    flow         "jellett": Jellett level curves L = const with arrows of the slow motion (viscous, dry: L is
                 conserved, so these curves are the orbits); "arrows": normalised (dW, dΘ) arrows on a coarse
                 grid; "auto": "jellett" where L is conserved, "arrows" otherwise (Contensou); "none"
    rolling_curve  draw U = 0 from the sampled field; default: only if neither equilibria nor a traced
                 "no-slip curve" are given
    jellett_levels number of level curves (int, placed at quantiles of L in the window) or explicit levels

    Shading marks where the nutation grows, (1/c) dc/dτ > 0.  Returns the Figure; one made here (ax=None) gets
    a fixed layout for its final limits and texts (`tippe_bif.plots._layout`), with the legend beside the axes.
    """
    if flow == "auto":
        flow = "jellett" if conserves_jellett else "arrows"
    if flow not in ("jellett", "arrows", "none"):
        raise ValueError(f"flow must be 'auto', 'jellett', 'arrows' or 'none'; got {flow!r}")
    if flow == "jellett" and not conserves_jellett:
        raise ValueError(
            f"Jellett's integral is not conserved under {model!r} friction: its level curves are not "
            "orbits; use flow='arrows'"
        )
    own_figure = ax is None
    if ax is None:
        fig = Figure(figsize=figsize)  # laid out at the end (`fit_single_axes`): no layout engine
        ax = fig.add_subplot()
    fig = ax.figure
    missing = [k for k in FIELD_KEYS if k not in field]
    if missing:
        raise ValueError(f"field lacks {', '.join(missing)}")
    W, T = np.asarray(field["W"], float), np.asarray(field["theta"], float)
    WW, TT = np.meshgrid(W, T)
    rates = {"c": field["c"], "L": field["L"], "U": field["U"], "W": field["dW"], "theta": field["dtheta"]}
    rates = {k: np.asarray(v, dtype=float) for k, v in rates.items()}
    if window is None:
        window = (W[0], W[-1], T[0], T[-1])
    window = tuple(float(v) for v in window)
    _keep_window(ax, window)
    singular = _straddles_singularity(WW)
    handles: list[Any] = []

    # nutation growth, shaded; NaN (theory not applicable) stays blank
    c = np.ma.masked_invalid(rates["c"])
    if np.ma.any(c > 0):
        cs = ax.contourf(
            W, T, c, levels=[0.0, np.inf], colors=[_GROW_FACE], hatches=["////"], zorder=0, antialiased=True
        )
        if hasattr(cs, "set_hatchcolor"):
            cs.set_hatchcolor(_GROW_HATCH)
            cs.set_hatch_linewidth(0.4)
        else:  # older matplotlib: hatches follow the edge colour
            cs.set_edgecolor(_GROW_HATCH)
            cs.set_linewidth(0.0)
    handles.append(Patch(facecolor=_GROW_FACE, edgecolor=_GROW_HATCH, hatch="////", lw=0.4, label="c grows"))

    # direction of the slow motion
    if flow == "jellett":
        L = np.where(singular, np.nan, rates["L"])
        finite = L[np.isfinite(L)]
        if np.isscalar(jellett_levels) and finite.size:
            n = int(jellett_levels)  # type: ignore[arg-type]
            # quantiles: evenly spread over the picture although L diverges near W = 0
            levels = np.unique(np.quantile(finite, (np.arange(n) + 0.5) / n))
        else:
            levels = np.asarray(jellett_levels if jellett_levels is not None else [], dtype=float)
        segs = [s for lv in levels for s in _contour_lines(W, T, L, lv)]
        if segs:
            # (rasterising these lines and the hatched fill in a PDF was measured: at the grids used here it
            # makes the PDF larger and slower -- one full-figure raster pass per rasterised artist -- so both
            # stay vector; see benchmarks/bench_figures.py)
            ax.add_collection(LineCollection(segs, colors="0.45", linewidths=0.6, zorder=2), autolim=False)
            pts, tans = _arrow_points_along(segs, window, spacing=0.16)
            if len(pts):
                # the slow rates at the arrow points, interpolated from the stored grid (only their sign matters)
                dW_pts = _interpolate(W, T, rates["W"], pts)
                dT_pts = _interpolate(W, T, rates["theta"], pts)
                ux, uy, speed = _unit_axes_direction(dW_pts, dT_pts, window)
                # orient the contour's own tangent by the flow: arrows then lie exactly on the curves
                sign = np.sign(tans[:, 0] * ux + tans[:, 1] * uy)
                ok = np.isfinite(sign) & (sign != 0) & (speed > 1e-9)
                if ok.any():
                    _quiver_unit(
                        ax,
                        pts[ok, 0],
                        pts[ok, 1],
                        sign[ok] * tans[ok, 0],
                        sign[ok] * tans[ok, 1],
                        window,
                        length=0.03,
                        color="0.3",
                    )
            handles.append(Line2D([], [], color="0.45", lw=0.6, label="L = const, slow motion →"))
    elif flow == "arrows":
        nx, ny = 19, 13
        stepx, stepy = max(1, len(W) // nx), max(1, len(T) // ny)
        off_x, off_y = stepx // 2, stepy // 2
        Xs, Ys = WW[off_y::stepy, off_x::stepx], TT[off_y::stepy, off_x::stepx]
        ux, uy, speed = _unit_axes_direction(
            rates["W"][off_y::stepy, off_x::stepx], rates["theta"][off_y::stepy, off_x::stepx], window
        )
        ok = np.isfinite(ux) & np.isfinite(uy) & (speed > 0)
        if ok.any():
            _quiver_unit(ax, Xs[ok], Ys[ok], ux[ok], uy[ok], window, length=0.035, color="0.35")
        handles.append(
            Line2D([], [], color="0.35", marker=r"$\rightarrow$", ls="none", ms=9, label="direction of (dW, dΘ)")
        )

    # rolling curve U = 0 (for viscous friction the equilibria; drawn when no equilibria are supplied)
    if rolling_curve is None:
        rolling_curve = not equilibria and not any(_get(c, "kind") == "no-slip curve" for c in curves or ())
    if rolling_curve:
        U = np.where(singular, np.nan, rates["U"])
        ns_color, ns_lw, ns_ls, _label = _CURVE_STYLE["no-slip curve"]
        drew = False
        for seg in _contour_lines(W, T, U, 0.0):
            ax.plot(seg[:, 0], seg[:, 1], color=ns_color, lw=ns_lw, ls=ns_ls, zorder=4)
            drew = True
        if drew:
            handles.append(Line2D([], [], color=ns_color, lw=ns_lw, ls=ns_ls, label="U = 0 (rolling)"))

    drawn_kinds = []
    for cv in curves or ():
        kind = str(_get(cv, "kind", ""))
        color, lw, ls, label = _CURVE_STYLE.get(kind, ("0.4", 0.8, "-", kind))
        for _flag, idx in _finite_runs(_get(cv, "W"), _get(cv, "theta")):
            ax.plot(
                np.asarray(cv.W, float)[idx],
                np.asarray(cv.theta, float)[idx],
                color=color,
                lw=lw,
                ls=ls,
                zorder=4 if kind == "no-slip curve" else 3,
            )
            if kind not in drawn_kinds:
                drawn_kinds.append(kind)
    for kind in sorted(drawn_kinds, key=lambda k: list(_CURVE_STYLE).index(k) if k in _CURVE_STYLE else 99):
        color, lw, ls, label = _CURVE_STYLE.get(kind, ("0.4", 0.8, "-", kind))
        handles.append(Line2D([], [], color=color, lw=lw, ls=ls, label=label))

    bnd_color = "#7A3E9D"
    drew_b = False
    for br in boundaries or ():
        for _flag, idx in _finite_runs(_get(br, "W"), _get(br, "theta")):
            ax.plot(np.asarray(br.W, float)[idx], np.asarray(br.theta, float)[idx], color=bnd_color, lw=0.9, zorder=3)
            drew_b = True
    if drew_b:
        # a boundary ends where it leaves the window or runs into W = 0: its EPs carry no dynamics
        _draw_special_points(ax, boundaries, "W", "theta", color=bnd_color, skip=("EP",))
        handles.append(Line2D([], [], color=bnd_color, lw=0.9, label="nutation boundary dc/dτ = 0"))

    handles += _draw_branches(
        ax, equilibria, "W", "theta", color="black", labels=("equilibria, stable", "equilibria, unstable")
    )
    handles += special_point_handles(equilibria, "black")

    _keep_window(ax, window)
    ax.set_xlabel(W_LABEL)
    ax.set_ylabel(THETA_LABEL)
    ax.tick_params(labelsize=8)
    if title is True:
        ax.set_title(
            f"{_model_title(model, model_title)} friction, λ = {lam:g}\n({_params_text(alpha, mu, rho)})",
            fontsize=9,
            y=TITLE_Y,
        )
    elif title:
        ax.set_title(str(title), fontsize=9, y=TITLE_Y)
    ax._tippe_handles = handles  # picked up by comparison_grid for a single shared legend
    legend_box = None
    if legend:
        # outside the axes: the interesting structure fills the whole window
        legend_box = ax.legend(
            handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=False, borderaxespad=0.0
        )
    if own_figure:
        fit_single_axes(fig, ax, legend=legend_box, legend_anchor_x=1.02)
    return fig


def portrait_arguments(products: ProductFolder, name: str) -> dict[str, Any]:
    """Keyword arguments of `phase_portrait` from the stored portrait product `name` (e.g. "portraits/dry_lam0.9")."""
    meta = products.json(name)
    top = meta["top"]
    return dict(
        field=products.arrays(name),
        lam=meta["lam"],
        alpha=top["alpha"],
        mu=top["mu"],
        rho=top["rho"],
        window=tuple(meta["window"]),
        equilibria=curves_from_docs(meta["equilibria"]),
        boundaries=curves_from_docs(meta["boundaries"]),
        curves=curves_from_docs(meta["curves"]),
        conserves_jellett=bool(meta["conserves_jellett"]),
        model_title=meta["model_title"],
    )


def render_portrait(products: ProductFolder, *, portrait: str) -> Figure:
    """The phase portrait of one stored (model, λ) product."""
    meta = products.json(portrait)
    return phase_portrait(None, meta["model"], **portrait_arguments(products, portrait))
