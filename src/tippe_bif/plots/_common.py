"""Shared drawing helpers and styles of the figures (labels, colours, special-point markers, polylines).

Private to `tippe_bif.plots`; the figure modules import from here.  Nothing here knows the physics.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.lines import Line2D

from tippe_bif.defaults import DEFAULT_WINDOW as DEFAULT_WINDOW  # re-exported for the figures

W_LABEL = "precession rate W (dimensionless)"
THETA_LABEL = "nutation angle Θ (rad)"
LAMBDA_LABEL = "λ = C/A"
L_LABEL = "Jellett constant L (dimensionless)"
TIME_LABEL = "time τ (dimensionless)"

# titles placed at the top of their axes (plus the usual pad): given explicitly, matplotlib skips measuring the
# axes' tick labels at every draw to see whether the title must move up (needed only for tick labels on top)
TITLE_Y = 1.0


# Okabe-Ito: distinguishable under the common colour-vision deficiencies and in greyscale print.
MODEL_COLORS = {"viscous": "#0072B2", "dry": "#D55E00", "contensou": "#009E73", "contensou_exact": "#CC79A7"}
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


SPECIAL_POINT_MEANING = {
    "LP": "LP: fold",
    "BP": "BP: branch point",
    "HB": "HB: nutation stability changes",
    "UZ": "UZ: crosses the no-slip curve",
    "EP": "EP: branch end (window edge or stop)",
}


def special_point_handles(branches, color) -> list:
    """Legend entries for the special-point markers that `branches` carry, in the order of SPECIAL_POINT_MEANING."""
    present = {str(_get(sp, "label", "")) for br in branches or () for sp in (_get(br, "special_points", ()) or ())}
    handles = []
    for label, meaning in SPECIAL_POINT_MEANING.items():
        if label in present and label in _SPECIAL_STYLE:
            marker, size, _annotate = _SPECIAL_STYLE[label]
            face = color if label == "EP" else "white"
            handles.append(
                Line2D([], [], ls="none", marker=marker, ms=size, mfc=face, mec=color, color=color, label=meaning)
            )
    return handles


_CURVE_STYLE = {  # kind -> colour, width, dashes, legend label (organising curves, see phase_portrait)
    # not black, not dashed: black dashes are unstable equilibria in these figures
    "no-slip curve": ("#1B7837", 2.0, (0, (0.8, 1.6)), "no-slip curve U = 0"),
    "nullcline dW=0": ("#0072B2", 0.9, (0, (3.0, 1.5)), "nullcline dW/dτ = 0"),
    "nullcline dTheta=0": ("#D55E00", 0.9, (0, (1.0, 1.0)), "nullcline dΘ/dτ = 0"),
}


# ----------------------------------------------------------------------------------------------- helpers
def _get(obj, name, default=None):
    """Attribute or mapping key: the inputs may be dataclasses, namedtuples or dicts."""
    if isinstance(obj, Mapping):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _keep_window(ax, window) -> None:
    """Set the limits to the window, only where they differ: on the shared axes of a grid every set_xlim is
    repeated on all the others.  Autoscaling off, as set_xlim would leave it."""
    ax.set_autoscale_on(False)
    if ax.get_xlim() != (window[0], window[1]):
        ax.set_xlim(window[0], window[1])
    if ax.get_ylim() != (window[2], window[3]):
        ax.set_ylim(window[2], window[3])


def _finite_point(x, y):
    """(float(x), float(y)) if both are finite numbers, else None: a point that cannot be drawn is skipped."""
    try:
        x, y = float(x), float(y)
    except (TypeError, ValueError):
        return None
    return (x, y) if np.isfinite(x) and np.isfinite(y) else None


def _model_title(model: str, title: str | None = None) -> str:
    """The title of a friction law as stored in its product (the plots do not import the model)."""
    return str(title) if title else str(model)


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

    zm: np.ma.MaskedArray = np.ma.masked_invalid(np.ma.asarray(z, dtype=float))
    if zm.count() == 0:
        return []
    gen = contourpy.contour_generator(x, y, zm, line_type=contourpy.LineType.Separate)
    return [seg for seg in gen.lines(level) if len(seg) >= 2]


def _arrow_points_along(segs, window, spacing):
    """Points spaced by `spacing` (axes fractions) along each polyline, with unit tangents in axes fractions."""
    sx, sy = window[1] - window[0], window[3] - window[2]
    pts: list[np.ndarray] = []
    tans: list[np.ndarray] = []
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
    # (greedy in curve order; each candidate tested against all kept ones at once)
    candidates = np.array(pts)
    keep: list[int] = []
    for i, p in enumerate(candidates):
        if not keep or np.hypot(*(candidates[keep] - p).T).min() >= 0.5 * spacing:
            keep.append(i)
    kept, kept_tans = candidates[keep], np.array(tans)[keep]
    return np.column_stack((window[0] + kept[:, 0] * sx, window[2] + kept[:, 1] * sy)), kept_tans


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
