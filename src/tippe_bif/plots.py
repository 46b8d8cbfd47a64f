"""Publication figures of the tippe top's slow dynamics: phase portraits, model comparisons, bifurcation
diagrams, two-parameter stability charts and validation time series.

Every function takes plain data (numpy arrays and duck-typed branch objects: only the attributes named in
the docstrings are read), draws on a `matplotlib.figure.Figure` made without pyplot (no global state, safe in
threads, no backend needed) and returns the Figure.  Nothing here writes files: the caller saves them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

__all__ = [
    "phase_portrait",
    "comparison_grid",
    "overlay_models",
    "bifurcation_diagram",
    "stability_chart",
    "time_series",
    "MODEL_COLORS",
    "W_LABEL",
    "THETA_LABEL",
    "LAMBDA_LABEL",
]

W_LABEL = "precession rate W (dimensionless)"
THETA_LABEL = "nutation angle Θ (rad)"
LAMBDA_LABEL = "λ = C/A"
L_LABEL = "Jellett constant L (dimensionless)"
TIME_LABEL = "time τ (dimensionless)"

DEFAULT_WINDOW = (-5.0, 5.0, 0.05, np.pi - 0.05)

# Okabe-Ito: distinguishable under the common colour-vision deficiencies and in greyscale print.
MODEL_COLORS = {"viscous": "#0072B2", "dry": "#D55E00", "contensou": "#009E73"}
_EXTRA_COLORS = ("#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")
_GROW_FACE = "#F3D9A4"  # pale amber: visible behind black lines, survives greyscale as a light tone
_GROW_HATCH = "#B8862B"
_SPECIAL_STYLE = {  # marker, size, annotate?
    "LP": ("s", 5.0, True),
    "BP": ("D", 5.0, True),
    "HB": ("^", 6.0, True),
    "EP": ("o", 3.0, False),  # end points clutter the picture and carry no dynamics: marked only
    "UZ": ("x", 5.0, True),
}


_CURVE_STYLE = {  # kind -> colour, width, dashes, legend label (organising curves, see phase_portrait)
    "no-slip curve": ("black", 1.1, (0, (6, 1.5, 1.5, 1.5)), "no-slip curve U = 0"),
    "nullcline dW=0": ("#0072B2", 0.9, (0, (3.0, 1.5)), "nullcline dW/dτ = 0"),
    "nullcline dTheta=0": ("#D55E00", 0.9, (0, (1.0, 1.0)), "nullcline dΘ/dτ = 0"),
}


# ----------------------------------------------------------------------------------------------- helpers
def _get(obj, name, default=None):
    """Attribute or mapping key: the inputs may be dataclasses, namedtuples or dicts."""
    if isinstance(obj, Mapping):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _finite_point(x, y):
    """(float(x), float(y)) if both are finite numbers, else None: a point that cannot be drawn is skipped."""
    try:
        x, y = float(x), float(y)
    except (TypeError, ValueError):
        return None
    return (x, y) if np.isfinite(x) and np.isfinite(y) else None


def _model_title(model: str) -> str:
    try:
        from tippe_bif.model.friction import get_friction_law

        return get_friction_law(model).title
    except Exception:  # an unknown name still deserves a figure
        return str(model)


def _conserves_jellett(model: str) -> bool:
    from tippe_bif.model.friction import get_friction_law

    return not get_friction_law(model).has_pivot_torque


def _model_color(model: str, index: int) -> str:
    return MODEL_COLORS.get(model, _EXTRA_COLORS[index % len(_EXTRA_COLORS)])


def _params_text(alpha=None, mu=None, rho=None) -> str:
    parts = [f"{s} = {v:g}" for s, v in (("α", alpha), ("μ", mu), ("ρ", rho)) if v is not None]
    return ", ".join(parts)


def _finite_runs(*arrays, flags=None):
    """Split polylines at non-finite points, and (if flags is given) wherever the flag changes.

    Yields (flag, index array).  A flag run is extended by the first point of the next run so that the
    pieces join: a stable part and the unstable part after it meet at a point instead of leaving a gap.
    """
    arrs = [np.asarray(a, dtype=float).ravel() for a in arrays]
    n = min(a.size for a in arrs) if arrs else 0
    finite = np.ones(n, dtype=bool)
    for a in arrs:
        finite &= np.isfinite(a[:n])
    fl = np.zeros(n, dtype=bool) if flags is None else np.broadcast_to(np.asarray(flags, dtype=bool).ravel(), (n,))
    i = 0
    while i < n:
        if not finite[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and finite[j + 1] and fl[j + 1] == fl[i]:
            j += 1
        stop = j + 1 if (j + 1 < n and finite[j + 1]) else j  # join to the next run of the other kind
        idx = np.arange(i, stop + 1)
        if idx.size >= 1:
            yield bool(fl[i]), idx
        i = j + 1


def _draw_branches(
    ax, branches, xattr, yattr, *, color, lw=1.6, labels=("stable", "unstable"), annotate=True, zorder=4
):
    """Stable parts solid, unstable parts dashed; returns legend handles (stable, unstable) actually drawn."""
    drawn = {True: None, False: None}
    for br in branches or ():
        x, y = _get(br, xattr), _get(br, yattr)
        if x is None or y is None:
            continue
        st = _get(br, "stable")
        if st is None:
            st = np.ones(np.size(x), dtype=bool)
        for flag, idx in _finite_runs(x, y, flags=st):
            xs, ys = np.asarray(x, float)[idx], np.asarray(y, float)[idx]
            (line,) = ax.plot(
                xs, ys, ls="-" if flag else (0, (4.0, 2.5)), color=color, lw=lw, zorder=zorder, solid_capstyle="round"
            )
            drawn[flag] = drawn[flag] or line
    _draw_special_points(ax, branches, xattr, yattr, color=color, annotate=annotate)
    handles = []
    if drawn[True] is not None:
        handles.append(Line2D([], [], color=color, lw=lw, ls="-", label=labels[0]))
    if drawn[False] is not None:
        handles.append(Line2D([], [], color=color, lw=lw, ls=(0, (4.0, 2.5)), label=labels[1]))
    return handles


def _draw_special_points(ax, branches, xattr, yattr, *, color, annotate=True, skip=()):
    """Markers by AUTO label; labels annotated, except where the same label already sits close by."""
    # shared by every call on this axes, so that overlaid models do not stack the same label three times
    placed: list[tuple[str, float, float]] = ax.__dict__.setdefault("_tippe_placed_labels", [])
    xl, yl = ax.get_xlim(), ax.get_ylim()
    for br in branches or ():
        for sp in _get(br, "special_points", ()) or ():
            label = str(_get(sp, "label", ""))
            if label in skip:
                continue
            xy = _finite_point(_get(sp, xattr), _get(sp, yattr))
            if xy is None:
                continue
            x, y = xy
            marker, size, labelled = _SPECIAL_STYLE.get(label, ("*", 6.0, True))
            ax.plot(
                [x],
                [y],
                marker=marker,
                ls="none",
                ms=size,
                mfc="white" if label != "EP" else color,
                mec=color,
                mew=1.2,
                zorder=6,
            )
            if not (annotate and labelled):
                continue
            # crude de-cluttering in axes fractions, deterministic (input order)
            sx, sy = (xl[1] - xl[0]) or 1.0, (yl[1] - yl[0]) or 1.0
            if any(lb == label and abs(px - x) / sx < 0.04 and abs(py - y) / sy < 0.04 for lb, px, py in placed):
                continue
            placed.append((label, x, y))
            ax.annotate(
                label,
                (x, y),
                xytext=(4, 4),
                textcoords="offset points",
                fontsize=7,
                color="black",
                zorder=7,
                annotation_clip=True,
                bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.75),
            )


def _straddles_singularity(Wg):
    """Grid points next to W = 0, where L and U pass through infinity: contouring across it draws false lines."""
    s = np.sign(Wg)
    bad = np.zeros(Wg.shape, dtype=bool)
    flip = s[:, 1:] != s[:, :-1]
    bad[:, 1:] |= flip
    bad[:, :-1] |= flip
    return bad | (Wg == 0)


def _contour_lines(x, y, z, level):
    """Polylines of z = level on the grid (x, y 1-D), masked points excluded; list of (N, 2) arrays."""
    import contourpy

    zm = np.ma.masked_invalid(np.ma.asarray(z, dtype=float))
    if zm.count() == 0:
        return []
    gen = contourpy.contour_generator(x, y, zm, line_type=contourpy.LineType.Separate)
    return [seg for seg in gen.lines(level) if len(seg) >= 2]


def _field_grid(model, *, lam, alpha, mu, rho, window, grid, amplitude):
    from tippe_bif.model.averaged import averaged_rates

    W = np.linspace(window[0], window[1], int(grid[0]))
    T = np.linspace(window[2], window[3], int(grid[1]))
    WW, TT = np.meshgrid(W, T)
    rates = averaged_rates(model, WW, TT, lam=lam, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
    return W, T, WW, TT, rates


def _arrow_points_along(segs, window, spacing):
    """Points spaced by `spacing` (axes fractions) along each polyline, with unit tangents in axes fractions."""
    sx, sy = window[1] - window[0], window[3] - window[2]
    pts, tans = [], []
    for seg in segs:
        q = np.column_stack(((seg[:, 0] - window[0]) / sx, (seg[:, 1] - window[2]) / sy))
        d = np.diff(q, axis=0)
        ds = np.hypot(d[:, 0], d[:, 1])
        s = np.concatenate(([0.0], np.cumsum(ds)))
        if s[-1] < 0.5 * spacing:
            continue
        for target in np.arange(0.5 * spacing, s[-1], spacing) if s[-1] >= spacing else [0.5 * s[-1]]:
            k = int(np.clip(np.searchsorted(s, target) - 1, 0, len(ds) - 1))
            if ds[k] == 0:
                continue
            f = (target - s[k]) / ds[k]
            pts.append(q[k] + f * d[k])
            tans.append(d[k] / ds[k])
    if not pts:
        return np.empty((0, 2)), np.empty((0, 2))
    # level curves crowd where they meet (W = 0, cos Θ = α): keep arrows at least `spacing`/2 apart
    keep: list[int] = []
    for i, p in enumerate(pts):
        if all(np.hypot(*(p - pts[k])) >= 0.5 * spacing for k in keep):
            keep.append(i)
    pts, tans = np.array(pts)[keep], np.array(tans)[keep]
    return np.column_stack((window[0] + pts[:, 0] * sx, window[2] + pts[:, 1] * sy)), tans


def _quiver_unit(ax, x, y, ux, uy, window, *, length, color, zorder=3, width=0.0035):
    """Arrows of equal on-screen length (axes fractions) in the direction (ux, uy) given in axes fractions."""
    sx, sy = window[1] - window[0], window[3] - window[2]
    return ax.quiver(
        x,
        y,
        ux * length * sx,
        uy * length * sy,
        angles="xy",
        scale_units="xy",
        scale=1.0,
        pivot="mid",
        color=color,
        width=width,
        headwidth=4.5,
        headlength=5.0,
        headaxislength=4.5,
        zorder=zorder,
    )


def _unit_axes_direction(dW, dT, window):
    sx, sy = window[1] - window[0], window[3] - window[2]
    ux, uy = np.asarray(dW, float) / sx, np.asarray(dT, float) / sy
    n = np.hypot(ux, uy)
    with np.errstate(all="ignore"):
        return ux / n, uy / n, n


# ------------------------------------------------------------------------------------------ phase portrait
def phase_portrait(
    ax=None,
    model="viscous",
    *,
    lam,
    alpha=0.2,
    mu=2.25,
    rho=0.07,
    window=DEFAULT_WINDOW,
    equilibria=(),
    boundaries=(),
    curves=(),
    grid=(300, 300),
    amplitude="paper",
    flow="auto",
    rolling_curve=None,
    jellett_levels=12,
    title=True,
    legend=True,
    figsize=(6.4, 4.6),
) -> Figure:
    """The slow (W, Θ) dynamics of one model at one λ.

    ax           an Axes to draw into, or None for a new Figure
    model        "viscous", "dry" or "contensou"
    window       (W_min, W_max, theta_min, theta_max)
    equilibria   branch objects (W, theta, stable, special_points) of the slow flow's equilibria
    boundaries   branch objects of the nutation boundaries (dc/dτ = 0), drawn thin
    curves       other traced curves (objects with kind, W, theta): "no-slip curve", "nullcline dW=0",
                 "nullcline dTheta=0" (the organising curves of a law without equilibria), drawn thin
    grid         (nW, nΘ) samples of the averaged field for the shading and the flow lines
    flow         "jellett": Jellett level curves L = const with arrows of the slow motion (viscous, dry: L is
                 conserved, so these curves are the orbits); "arrows": normalised (dW, dΘ) arrows on a coarse
                 grid; "auto": "jellett" where L is conserved, "arrows" otherwise (Contensou); "none"
    rolling_curve  draw U = 0 from the sampled field; default: only if neither equilibria nor a traced
                 "no-slip curve" are given
    jellett_levels number of level curves (int, placed at quantiles of L in the window) or explicit levels

    Shading marks where the nutation grows, (1/c) dc/dτ > 0.  Returns the Figure.
    """
    if flow == "auto":
        flow = "jellett" if _conserves_jellett(model) else "arrows"
    if flow not in ("jellett", "arrows", "none"):
        raise ValueError(f"flow must be 'auto', 'jellett', 'arrows' or 'none'; got {flow!r}")
    if flow == "jellett" and not _conserves_jellett(model):
        raise ValueError(
            f"Jellett's integral is not conserved under {model!r} friction: its level curves are not "
            "orbits; use flow='arrows'"
        )
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        ax = fig.add_subplot()
    fig = ax.figure
    window = tuple(float(v) for v in window)
    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])

    W, T, WW, TT, rates = _field_grid(
        model, lam=lam, alpha=alpha, mu=mu, rho=rho, window=window, grid=grid, amplitude=amplitude
    )
    singular = _straddles_singularity(WW)
    handles = []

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
            n = int(jellett_levels)
            # quantiles: evenly spread over the picture although L diverges near W = 0
            levels = np.unique(np.quantile(finite, (np.arange(n) + 0.5) / n))
        else:
            levels = np.asarray(jellett_levels if jellett_levels is not None else [], dtype=float)
        segs = [s for lv in levels for s in _contour_lines(W, T, L, lv)]
        if segs:
            ax.add_collection(LineCollection(segs, colors="0.45", linewidths=0.6, zorder=2), autolim=False)
            pts, tans = _arrow_points_along(segs, window, spacing=0.16)
            if len(pts):
                from tippe_bif.model.averaged import averaged_rates

                r = averaged_rates(model, pts[:, 0], pts[:, 1], lam=lam, alpha=alpha, mu=mu, rho=rho)
                ux, uy, speed = _unit_axes_direction(r["W"], r["theta"], window)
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
        drew = False
        for seg in _contour_lines(W, T, U, 0.0):
            ax.plot(seg[:, 0], seg[:, 1], color="black", lw=1.1, ls=(0, (6, 1.5, 1.5, 1.5)), zorder=4)
            drew = True
        if drew:
            handles.append(Line2D([], [], color="black", lw=1.1, ls=(0, (6, 1.5, 1.5, 1.5)), label="U = 0 (rolling)"))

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

    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])
    ax.set_xlabel(W_LABEL)
    ax.set_ylabel(THETA_LABEL)
    ax.tick_params(labelsize=8)
    if title is True:
        ax.set_title(f"{_model_title(model)} friction, λ = {lam:g}\n({_params_text(alpha, mu, rho)})", fontsize=9)
    elif title:
        ax.set_title(str(title), fontsize=9)
    ax._tippe_handles = handles  # picked up by comparison_grid for a single shared legend
    if legend:
        # outside the axes: the interesting structure fills the whole window
        ax.legend(
            handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=False, borderaxespad=0.0
        )
    return fig


def comparison_grid(
    portrait_data: Mapping, models: Sequence[str], lams: Sequence[float], *, figsize=None, suptitle=None
) -> Figure:
    """Phase portraits in a grid: a column per model, a row per λ, shared axes and one legend.

    portrait_data[(model, lam)] holds the keyword arguments of `phase_portrait` for that cell (lam may be
    left out; alpha, mu, rho, window, equilibria, boundaries, grid, ...).  A missing cell is left blank.
    """
    models, lams = list(models), list(lams)
    nr, nc = len(lams), len(models)
    fig = Figure(figsize=figsize or (3.2 * nc, 2.6 * nr + 0.7), layout="constrained")
    axes = fig.subplots(nr, nc, sharex=True, sharey=True, squeeze=False)
    handles: dict[str, object] = {}
    top = {}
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
            kw.update(legend=False, title=_model_title(model) if i == 0 else False)
            phase_portrait(ax, model, **kw)
            if j == nc - 1:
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
            ax.xaxis.label.set_fontsize(8)
            ax.yaxis.label.set_fontsize(8)
            ax.title.set_fontsize(8)
            for h in getattr(ax, "_tippe_handles", []):
                handles.setdefault(h.get_label(), h)
            top.setdefault("params", {k: kw.get(k, d) for k, d in (("alpha", 0.2), ("mu", 2.25), ("rho", 0.07))})
    for ax in axes.flat:
        ax.label_outer()  # shared axes: only the outer labels carry text
    if suptitle is None and "params" in top:
        suptitle = f"slow dynamics of the tippe top ({_params_text(**top['params'])})"
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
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
        fig.legend(
            handles=list(handles.values()),
            loc="outside lower center",
            ncol=min(len(handles), 4),
            fontsize=8,
            frameon=False,
        )
    return fig


# ------------------------------------------------------------------------------------------ overlays
def overlay_models(
    lam: float,
    data: Mapping[str, Mapping],
    *,
    alpha=None,
    mu=None,
    rho=None,
    window=DEFAULT_WINDOW,
    ax=None,
    figsize=(6.4, 4.6),
) -> Figure:
    """The models' nutation boundaries (thin) and equilibria (thick; stable solid, unstable dashed) on one axes.

    data[model] = {"equilibria": [branches], "boundaries": [branches]} (either may be missing).
    """
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        ax = fig.add_subplot()
    fig = ax.figure
    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])
    model_handles = []
    eq_models = [m for m, d in data.items() if list(_get(d, "equilibria", ()) or ())]
    for k, (model, d) in enumerate(data.items()):
        color = _model_color(model, k)
        for br in _get(d, "boundaries", ()) or ():
            for _flag, idx in _finite_runs(_get(br, "W"), _get(br, "theta")):
                ax.plot(
                    np.asarray(br.W, float)[idx],
                    np.asarray(br.theta, float)[idx],
                    color=color,
                    lw=0.8,
                    ls=(0, (1.0, 1.2)),
                    zorder=3,
                )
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
        model_handles.append(Patch(color=color, label=_model_title(model)))
    style_handles = [
        Line2D([], [], color="0.2", lw=1.8, ls="-", label="equilibria, stable"),
        Line2D([], [], color="0.2", lw=1.8, ls=(0, (4.0, 2.5)), label="equilibria, unstable"),
        Line2D([], [], color="0.2", lw=0.8, ls=(0, (1.0, 1.2)), label="nutation boundary"),
    ]
    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])
    ax.set_xlabel(W_LABEL)
    ax.set_ylabel(THETA_LABEL)
    extra = _params_text(alpha, mu, rho)
    ax.set_title(f"friction models compared, λ = {lam:g}" + (f"\n({extra})" if extra else ""), fontsize=9)
    # one legend (a second one added with add_artist escapes constrained layout and gets clipped)
    spacer = Line2D([], [], ls="none", label=" ")
    ax.legend(
        handles=model_handles + [spacer] + style_handles,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        fontsize=7,
        frameon=False,
        borderaxespad=0.0,
    )
    return fig


def bifurcation_diagram(
    branches_by_model: Mapping[str, Sequence],
    *,
    L: float,
    lam_range=(0.6, 1.5),
    alpha=None,
    mu=None,
    rho=None,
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
        model_handles.append(Line2D([], [], color=color, lw=1.6, label=_model_title(model)))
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
    style = [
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


_LOCUS_STYLE = {"BP": ("#0072B2", "-"), "LP": ("#D55E00", (0, (5, 2))), "HB": ("#009E73", (0, (1.5, 1.5)))}


def stability_chart(
    loci: Sequence,
    *,
    points: Sequence = (),
    regions: Sequence = (),
    lam_range=None,
    L_range=None,
    title=None,
    alpha=None,
    mu=None,
    rho=None,
    thresholds=None,
    ax=None,
    figsize=(6.4, 4.6),
) -> Figure:
    """The (λ, L) plane: loci of special points continued in two parameters, codimension-2 points, regions.

    loci     objects or dicts with label (e.g. "BP Θ=0", "LP", "HB") and arrays lam, L
    points   objects or dicts with label, lam, L (codimension-2 points), marked and annotated
    regions  objects or dicts with text (or label), lam, L: annotations placed at (lam, L)
    thresholds  optional {"upright": (lam, L), "inverted": (lam, L)}: the stability thresholds of the vertical
             states from the full equations (as Jellett values), drawn as small markers (a check of the loci)
    """
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        ax = fig.add_subplot()
    fig = ax.figure
    counts: dict[str, int] = {}
    for k, locus in enumerate(loci):
        label = str(_get(locus, "label", f"locus {k + 1}"))
        kind = label.split()[0].upper() if label else ""
        color, ls = _LOCUS_STYLE.get(kind, (_EXTRA_COLORS[k % len(_EXTRA_COLORS)], "-"))
        n = counts.get(kind, 0)
        counts[kind] = n + 1
        if n and kind in _LOCUS_STYLE:  # a second BP locus (Θ = π after Θ = 0): same colour, other dashes
            ls = [(0, (6, 1.5, 1.5, 1.5)), (0, (3, 1)), (0, (8, 2))][(n - 1) % 3]
        first = True
        for _flag, idx in _finite_runs(_get(locus, "lam"), _get(locus, "L")):
            ax.plot(
                np.asarray(_get(locus, "lam"), float)[idx],
                np.asarray(_get(locus, "L"), float)[idx],
                color=color,
                ls=ls,
                lw=1.6,
                label=label if first else None,
            )
            first = False
    for state, marker in (("upright", "o"), ("inverted", "s")):
        lam_t, L_t = (thresholds or {}).get(state, ((), ()))
        lam_t, L_t = np.asarray(lam_t, float), np.asarray(L_t, float)
        ok = np.isfinite(lam_t) & np.isfinite(L_t)
        if ok.any():
            ax.plot(
                lam_t[ok][::3],
                L_t[ok][::3],
                marker=marker,
                ls="none",
                ms=3.0,
                mfc="none",
                mec="0.2",
                mew=0.6,
                zorder=5,
                label=f"{state} threshold, full equations",
            )
    for pt in points:
        lab, xy = str(_get(pt, "label", "")), _finite_point(_get(pt, "lam"), _get(pt, "L"))
        if xy is None:
            continue
        x, y = xy
        ax.plot([x], [y], marker="o", ls="none", ms=6, mfc="black", mec="white", mew=0.8, zorder=6)
        ax.annotate(
            lab,
            (x, y),
            xytext=(5, 5),
            textcoords="offset points",
            fontsize=8,
            zorder=7,
            bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8),
        )
    for rg in regions:
        text = _get(rg, "text", None) or _get(rg, "label", "")
        x, y = float(_get(rg, "lam")), float(_get(rg, "L"))
        ax.text(
            x,
            y,
            str(text),
            fontsize=8,
            ha="center",
            va="center",
            style="italic",
            color="0.25",
            clip_on=True,
            bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.8", alpha=0.85),
        )
        ax.update_datalim([(x, y)])  # text does not enter autoscaling: an annotation must not fall outside
    ax.autoscale_view()
    if lam_range is not None:
        ax.set_xlim(*lam_range)
    if L_range is not None:
        ax.set_ylim(*L_range)
    ax.set_xlabel(LAMBDA_LABEL)
    ax.set_ylabel(L_LABEL)
    extra = _params_text(alpha, mu, rho)
    ax.set_title(title or ("stability chart in the (λ, L) plane" + (f" ({extra})" if extra else "")), fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=False, borderaxespad=0.0)
    return fig


_SERIES_LABELS = {
    "theta": "Θ (rad)",
    "Theta": "Θ (rad)",
    "c": "nutation amplitude c",
    "E": "energy E",
    "L": "Jellett's L",
    "W": "W",
}


def time_series(
    t,
    series: Mapping[str, np.ndarray],
    *,
    averaged: Mapping[str, np.ndarray] | None = None,
    t_averaged=None,
    labels: Mapping[str, str] | None = None,
    title: str | None = None,
    full_label="full equations",
    averaged_label="averaged",
    figsize=None,
) -> Figure:
    """Small multiples, one panel per series (Θ(t), c(t), E(t), L(t), ...), sharing the time axis.

    series      name -> values of the full simulation at times t (thin line)
    averaged    name -> values of the averaged solution at times t_averaged (default t), drawn over it (thick
                dashed); names absent from `series` get their own panel
    """
    averaged = dict(averaged or {})
    names = list(series) + [n for n in averaged if n not in series]
    labels = {**_SERIES_LABELS, **(labels or {})}
    n = max(len(names), 1)
    fig = Figure(figsize=figsize or (6.4, 1.5 * n + 0.9), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    t = np.asarray(t, dtype=float)
    ta = t if t_averaged is None else np.asarray(t_averaged, dtype=float)
    for ax, name in zip(axes, names):
        if name in series:
            for _f, idx in _finite_runs(t, series[name]):
                ax.plot(t[idx], np.asarray(series[name], float)[idx], color="#0072B2", lw=0.7)
        if name in averaged:
            for _f, idx in _finite_runs(ta, averaged[name]):
                ax.plot(ta[idx], np.asarray(averaged[name], float)[idx], color="black", lw=1.8, ls=(0, (5, 2)))
        ax.set_ylabel(labels.get(name, name), fontsize=8)
        ax.tick_params(labelsize=8)
        ax.set_xlabel(TIME_LABEL)
        ax.label_outer()
    handles = []
    if series:
        handles.append(Line2D([], [], color="#0072B2", lw=0.7, label=full_label))
    if averaged:
        handles.append(Line2D([], [], color="black", lw=1.8, ls=(0, (5, 2)), label=averaged_label))
    if handles:
        fig.legend(handles=handles, loc="outside upper right", ncol=len(handles), fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def boundary_family(
    family, *, model, window=DEFAULT_WINDOW, alpha=None, mu=None, rho=None, figsize=(6.4, 4.6)
) -> Figure:
    """How the nutation boundaries move with λ: family = [(λ, branches)], one colour per λ (viridis)."""
    import matplotlib
    from matplotlib import cm, colors

    from tippe_bif.model.friction import get_friction_law

    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.subplots()
    lams = [lam for lam, _ in family]
    norm = colors.Normalize(vmin=min(lams), vmax=max(lams)) if lams else colors.Normalize(0, 1)
    cmap = matplotlib.colormaps["viridis"]
    for lam, branches in family:
        for br in branches:
            W, th = np.asarray(br.W, float), np.asarray(br.theta, float)
            ok = np.isfinite(W) & np.isfinite(th)
            ax.plot(W[ok], th[ok], color=cmap(norm(lam)), lw=1.0)
    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])
    ax.set_xlabel(W_LABEL)
    ax.set_ylabel(THETA_LABEL)
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label=LAMBDA_LABEL)
    par = ", ".join(f"{k} = {v:g}" for k, v in (("α", alpha), ("μ", mu), ("ρ", rho)) if v is not None)
    ax.set_title(
        f"nutation boundaries dc/dτ = 0 as λ varies, {get_friction_law(model).title} friction\n({par})", fontsize=10
    )
    return fig
