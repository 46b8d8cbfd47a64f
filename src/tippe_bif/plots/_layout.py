"""Fixed figure layouts: axes rectangles computed from the sizes of the texts in the margins, no layout engine.

Why: a constrained layout finds the margins by laying out every artist of the figure twice more (about two
invisible draws), and a figure that has a layout engine gets one more invisible draw in every ``savefig``.  The
figures placed here have a known structure -- a grid of axes with tick labels, axis labels and titles, a legend on
one side, a few texts of known place -- so their margins follow from measuring those few texts (unhinted font
metrics, the same for every dpi and backend) plus fixed paddings.  tests/test_plots.py checks on the drawn figures
that nothing is clipped and that the legends overlap no axes.

The layout is fixed for the limits and texts the figure has when it is placed: the ticks are pinned to those the
locator draws inside the limits, the axis labels to their places.  A caller who changes limits or texts of a
returned Figure afterwards gives it a layout engine (``fig.set_layout_engine("constrained")``, then sets the
locators back with ``ax.xaxis.set_major_locator(AutoLocator())`` if the limits changed).

Private to `tippe_bif.plots`.  Lengths are in inches unless named otherwise.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable

import matplotlib as mpl
import numpy as np
from matplotlib import cbook
from matplotlib.font_manager import FontProperties, findfont, get_font
from matplotlib.textpath import TextToPath
from matplotlib.ticker import FixedLocator

POINT = 1.0 / 72.0
EDGE_PAD = 0.06  # between the outermost text and the figure's edge (constrained layout: 3 pt)
# unhinted metrics (those of the PDF) are within a few per cent of the hinted ones Agg draws: keep that much spare
# room; heights more, as hinting rounds them up to whole pixels (measured: up to 13 % taller at 72 dpi, 3 % at
# 150; the rest of such a difference falls in the pads)
SPARE = 1.04
HEIGHT_SPARE = 1.1

_TEXT_TO_PATH = TextToPath()


def text_size(text: str, prop: FontProperties) -> tuple[float, float]:
    """(width, height) in inches of a text as Text draws it, lines split at newlines (mathtext understood)."""
    if not text:
        return 0.0, 0.0
    # a copy as the key: FontProperties hash by value, and the caller's may change later
    return _text_size(str(text), prop.copy())


@functools.lru_cache(maxsize=1024)  # the same tick labels, titles and legend entries recur in every figure
def _text_size(text: str, prop: FontProperties) -> tuple[float, float]:
    lines = text.split("\n")
    sizes = [
        _TEXT_TO_PATH.get_text_width_height_descent(line, prop, ismath=cbook.is_math_text(line))
        if line
        else (0.0, 0.0, 0.0)
        for line in lines
    ]
    width = max(w for w, _h, _d in sizes)
    # the height as Text._get_layout stacks lines, the larger of its two ways:
    # - matplotlib >= 3.11 (linespacing "normal"): each line at least as high and deep as the font's ascender and
    #   descender, plus half the font's line gap above and below when there are several lines;
    min_ascent, min_descent, line_gap = _font_height_metrics(prop)
    gap = line_gap if len(lines) > 1 else 0.0
    normal = sum(max(h - d, min_ascent) + max(d, min_descent) + gap for _w, h, d in sizes)
    # - before (linespacing 1.2): each line at least as tall and deep as "lp", the next baseline lower by the
    #   previous descent plus 1.2 x its ascent
    _w, lp_height, lp_descent = _TEXT_TO_PATH.get_text_width_height_descent("lp", prop, ismath=False)
    fixed = descent = 0.0
    for i, (_w, h, d) in enumerate(sizes):
        ascent = max(h, lp_height) - max(d, lp_descent)
        fixed += ascent if i == 0 else descent + 1.2 * max(ascent, lp_height - lp_descent)
        descent = max(d, lp_descent)
    fixed += descent
    return SPARE * width * POINT, HEIGHT_SPARE * max(normal, fixed) * POINT


def _font_height_metrics(prop: FontProperties) -> tuple[float, float, float]:
    """(ascender, descender, line gap) in points of the font Text uses for prop (its OS/2 or hhea table)."""
    font = get_font(findfont(prop))
    head = font.get_sfnt_table("head")
    os2, hhea = font.get_sfnt_table("OS/2"), font.get_sfnt_table("hhea")
    if head is not None:
        scale = prop.get_size_in_points() / head["unitsPerEm"]
        if os2 is not None:
            return os2["sTypoAscender"] * scale, -os2["sTypoDescender"] * scale, os2["sTypoLineGap"] * scale
        if hhea is not None:
            return hhea["ascent"] * scale, -hhea["descent"] * scale, hhea["lineGap"] * scale
    _w, h, d = _TEXT_TO_PATH.get_text_width_height_descent("lp", prop, ismath=False)
    return h - d, d, 0.0


def _texts_extent(texts: Iterable, axis: int) -> float:
    """The largest width (axis 0) or height (axis 1) of visible, non-empty matplotlib Text objects."""
    best = 0.0
    for t in texts:
        if t.get_visible() and t.get_text():
            best = max(best, text_size(t.get_text(), t.get_fontproperties())[axis])
    return best


def _in_view(axis, locs) -> list[bool]:
    """Which tick locations matplotlib draws: those inside the view limits (to rounding)."""
    lo, hi = sorted(axis.get_view_interval())
    slack = 1e-9 * (hi - lo)
    return [bool(lo - slack <= x <= hi + slack) for x in locs]


def drawn_tick_labels(axis) -> list:
    """The major tick labels of an Axis for its current limits, as drawn (the locator's ticks inside the view)."""
    axis.get_majorticklabels()  # sets the labels' texts
    locs = axis.get_majorticklocs()
    return [t.label1 for t, shown in zip(axis.get_major_ticks(len(locs)), _in_view(axis, locs)) if shown]


def tick_label_extent(ax, which: str) -> float:
    """Width of the y tick labels (which="y") or height of the x tick labels ("x") plus ticks and pads, or 0 if
    the labels are hidden (shared axes)."""
    axis = ax.yaxis if which == "y" else ax.xaxis
    extent = _texts_extent(drawn_tick_labels(axis), 0 if which == "y" else 1)
    if extent == 0.0:
        return axis.get_major_ticks()[0].get_tick_padding() * POINT if axis.get_major_ticks() else 0.0
    tick = axis.get_major_ticks()[0]
    return extent + (tick.get_tick_padding() + tick.get_pad()) * POINT


def axis_label_extent(ax, which: str) -> float:
    """Thickness of the x label (its height) or y label (its rotated width) plus the label pad, 0 if none."""
    axis = ax.yaxis if which == "y" else ax.xaxis
    label = axis.label
    if not (label.get_visible() and label.get_text()):
        return 0.0
    return text_size(label.get_text(), label.get_fontproperties())[1] + axis.labelpad * POINT


def title_extent(ax) -> float:
    """Height of the axes title (centre title) plus its pad, 0 if none."""
    title = ax.title
    if not (title.get_visible() and title.get_text()):
        return 0.0
    return text_size(title.get_text(), title.get_fontproperties())[1] + mpl.rcParams["axes.titlepad"] * POINT


def legend_size(legend, ncol: int = 1) -> tuple[float, float]:
    """(width, height) of a legend laid out in ncol columns, from its texts and its own paddings."""
    texts = [t for t in legend.get_texts()]
    if not texts:
        return 0.0, 0.0
    fontsize = texts[0].get_fontsize() * POINT
    sizes = [text_size(t.get_text(), t.get_fontproperties()) for t in texts]
    # columns as Legend makes them: the entries in order, split by np.array_split into ncol nearly equal runs
    bounds = np.cumsum([0] + [len(chunk) for chunk in np.array_split(np.arange(len(sizes)), ncol)])
    columns = [sizes[a:b] for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
    nrows = max(len(col) for col in columns)
    handle = (legend.handlelength + legend.handletextpad) * fontsize
    width = sum(handle + max(w for w, _h in col) for col in columns)
    width += (len(columns) - 1) * legend.columnspacing * fontsize + 2 * legend.borderpad * fontsize
    row = max(max(h for _w, h in sizes), legend.handleheight * fontsize)
    height = nrows * row + (nrows - 1) * legend.labelspacing * fontsize + 2 * legend.borderpad * fontsize
    return width, height


def pin_ticks(ax) -> None:
    """Fix the major ticks at those the locator puts inside the current limits: the same ticks and labels, but
    the locator's ticks beyond the limits (made and updated at every draw, never drawn) are not made."""
    for axis in (ax.xaxis, ax.yaxis):
        locs = axis.get_majorticklocs()
        axis.set_major_locator(FixedLocator([float(x) for x, shown in zip(locs, _in_view(axis, locs)) if shown]))


def pin_axis_labels(ax) -> None:
    """Fix the axis labels where matplotlib would put them (beyond the tick labels by the label pad), in axes
    fractions: matplotlib otherwise measures every tick label at every draw to find that place."""
    fw, fh = (float(v) for v in ax.figure.get_size_inches())
    box = ax.get_position()
    width, height = box.width * fw, box.height * fh
    ax.xaxis.set_label_coords(0.5, -(tick_label_extent(ax, "x") + ax.xaxis.labelpad * POINT) / height)
    ax.yaxis.set_label_coords(-(tick_label_extent(ax, "y") + ax.yaxis.labelpad * POINT) / width, 0.5)


def fit_single_axes(fig, ax, *, legend=None, legend_anchor_x: float = 1.02) -> None:
    """Place the only axes of fig so that its tick labels, axis labels and title fit, and a legend put at
    ``loc="upper left", bbox_to_anchor=(legend_anchor_x, 1), borderaxespad=0`` (axes fractions) fits to its right."""
    fw, fh = (float(v) for v in fig.get_size_inches())
    pin_ticks(ax)  # first: the ticks beyond the limits are then never made
    left = EDGE_PAD + axis_label_extent(ax, "y") + tick_label_extent(ax, "y")
    bottom = EDGE_PAD + axis_label_extent(ax, "x") + tick_label_extent(ax, "x")
    top = EDGE_PAD + max(title_extent(ax), 0.5 * _texts_extent(drawn_tick_labels(ax.yaxis), 1))
    legend_width, legend_height = legend_size(legend) if legend is not None else (0.0, 0.0)
    if legend_height > fh - top - EDGE_PAD:  # hangs from the axes' top edge
        raise ValueError(f"figure of {fh:g} in too low for its legend of {legend_height:.2f} in")
    # the axes width w solves left + legend_anchor_x * w + legend_width + EDGE_PAD = figure width
    width = (fw - left - EDGE_PAD - legend_width) / (legend_anchor_x if legend is not None else 1.0)
    if legend is None:
        # the last x tick label may stick out by half its width
        width -= 0.5 * _texts_extent(drawn_tick_labels(ax.xaxis), 0)
    if width <= 0.2 * fw or fh - top - bottom <= 0.2 * fh:
        raise ValueError(f"figure of {fw:g} x {fh:g} in too small for its labels and legend")
    fig.subplots_adjust(left=left / fw, right=(left + width) / fw, bottom=bottom / fh, top=1.0 - top / fh)
    pin_axis_labels(ax)


def fit_grid(
    fig,
    axes: np.ndarray,
    *,
    wgap: float = 0.12,
    hgap: float = 0.12,
    right_text: float = 0.0,
    right_text_anchor_x: float = 1.0,
    suptitle=None,
    legend=None,
    legend_ncol: int = 1,
) -> None:
    """Place a 2-D array of subplots (one gridspec) with the given gaps between inner axes (inches): room for the
    labels of the outer axes (call `label_outer` first), column titles on the top row, a text of thickness
    right_text at ``x = right_text_anchor_x`` (axes fraction) right of the last column, a suptitle (made with
    ``va="top"``, moved to the top edge) and a figure legend (``loc="lower center"``, moved to the bottom edge)."""
    fw, fh = (float(v) for v in fig.get_size_inches())
    nrows, ncols = axes.shape
    for ax in axes.flat:
        pin_ticks(ax)  # first: the ticks beyond the limits are then never made
    left = EDGE_PAD + max(axis_label_extent(a, "y") + tick_label_extent(a, "y") for a in axes[:, 0])
    bottom = EDGE_PAD + max(axis_label_extent(a, "x") + tick_label_extent(a, "x") for a in axes[-1, :])
    top = EDGE_PAD + max(title_extent(a) for a in axes[0, :])
    if suptitle is not None and suptitle.get_text():
        suptitle.set_y(1.0 - EDGE_PAD / fh)
        top += text_size(suptitle.get_text(), suptitle.get_fontproperties())[1] + EDGE_PAD
    if legend is not None:
        legend.set_bbox_to_anchor((0.5, EDGE_PAD / fh), transform=fig.transFigure)
        legend_width, legend_height = legend_size(legend, legend_ncol)
        if legend_width > fw - 2 * EDGE_PAD:
            raise ValueError(f"figure of {fw:g} in too narrow for its legend of {legend_width:.2f} in")
        bottom += legend_height + EDGE_PAD
    # the axes width w solves left + ncols w + (ncols - 1) wgap + (anchor - 1) w + right_text + EDGE_PAD = width
    width = (fw - left - (ncols - 1) * wgap - right_text - EDGE_PAD) / (ncols + right_text_anchor_x - 1.0)
    height = (fh - top - bottom - (nrows - 1) * hgap) / nrows
    if width <= 0.1 or height <= 0.1:
        raise ValueError(f"figure of {fw:g} x {fh:g} in too small for {nrows} x {ncols} axes and their labels")
    right = left + ncols * width + (ncols - 1) * wgap
    fig.subplots_adjust(
        left=left / fw,
        right=right / fw,
        bottom=bottom / fh,
        top=1.0 - top / fh,
        wspace=wgap / width,
        hspace=hgap / height,
    )
    for ax in axes.flat:
        pin_axis_labels(ax)
