"""Figure of an outcome map: the full motion's end states as a categorical map, the averaged theory drawn on it.

Drawn from stored data only (the rows of outcome_map.csv and the theory lines computed with them); imports neither
tippe_bif.model nor tippe_bif.analysis.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

FINAL_COLOURS = {"upright": "#9ecae1", "tilted": "#fdd49e", "inverted": "#a1d99b"}
AXIS_LABELS = {"lam": "λ = C/A", "spin": "launch spin n", "tilt": "launch tilt (rad)", "eps": "ε", "alpha": "α"}


def _centres_to_edges(v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def outcome_map_figure(
    rows: Sequence[Mapping[str, Any]],
    spec: Mapping[str, Any],
    label: str,
    lines: Mapping[str, Any],
    path: Path,
    dpi: int = 150,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    xn, yn = spec["x"]["name"], spec["y"]["name"]
    xs = np.array(sorted({float(r[xn]) for r in rows}))
    ys = np.array(sorted({float(r[yn]) for r in rows}))
    order = list(FINAL_COLOURS)
    grid = np.full((len(ys), len(xs)), np.nan)
    chi = np.full_like(grid, np.nan)
    for r in rows:
        i, j = int(np.searchsorted(ys, float(r[yn]))), int(np.searchsorted(xs, float(r[xn])))
        grid[i, j] = order.index(r["final"])
        if r.get("model") == "dry":
            # no slide end within the slide window (empty) counts as far outside the cone
            value = r.get("stick_ratio_slide")
            chi[i, j] = float(value) if value not in (None, "") else 10.0
    fig, ax = plt.subplots(figsize=(6.4, 6.4), layout="constrained")
    ax.pcolormesh(
        _centres_to_edges(xs),
        _centres_to_edges(ys),
        grid,
        cmap=ListedColormap(list(FINAL_COLOURS.values())),
        vmin=-0.5,
        vmax=2.5,
        shading="flat",
    )
    bad = [r for r in rows if not r["agrees"]]
    if bad:
        ax.plot([r[xn] for r in bad], [r[yn] for r in bad], "kx", ms=6, mew=1.2)
    unsettled = [r for r in rows if not r["settled"]]
    if unsettled:
        ax.plot([r[xn] for r in unsettled], [r[yn] for r in unsettled], "o", mfc="none", mec="0.3", ms=9, mew=0.8)
    handles: list[Any] = [Patch(color=c, label=f"full motion: {k}") for k, c in FINAL_COLOURS.items()]
    handles.append(Line2D([], [], ls="none", marker="x", color="k", label="sliding theory disagrees"))
    if unsettled:
        handles.append(Line2D([], [], ls="none", marker="o", mfc="none", mec="0.3", label="not settled by t_max"))
    styles = {
        "upright_threshold": ("k", "-", "upright threshold n0 (unstable above)"),
        "inverted_threshold": ("tab:purple", "--", "launch spin that leaves the inverted state stable"),
    }
    for key, (colour, ls, text) in styles.items():
        if key in lines:
            lx, ly = np.asarray(lines[key]["x"], float), np.asarray(lines[key]["y"], float)
            ax.plot(lx, ly, color=colour, ls=ls, lw=1.4)
            handles.append(Line2D([], [], color=colour, ls=ls, label=text))
    for lam_edge in lines.get("window", []):
        ax.axvline(lam_edge, color="0.35", ls=":", lw=1.2)
    if lines.get("window"):
        handles.append(Line2D([], [], color="0.35", ls=":", label="inversion window 1/(1±α)"))
    if np.isfinite(chi).sum() >= 4 and len(xs) > 1 and len(ys) > 1 and np.nanmin(chi) < 1 < np.nanmax(chi):
        ax.contour(xs, ys, chi, levels=[1.0], colors="tab:red", linewidths=1.6)
        handles.append(Line2D([], [], color="tab:red", label="stick ratio after the slide χ = 1 (slip dies below)"))
    x_edges, y_edges = _centres_to_edges(xs), _centres_to_edges(ys)
    ax.set_xlim(float(x_edges[0]), float(x_edges[-1]))
    ax.set_ylim(float(y_edges[0]), float(y_edges[-1]))
    ax.set_xlabel(AXIS_LABELS[xn])
    ax.set_ylabel(AXIS_LABELS[yn])
    frac = np.mean([bool(r["agrees"]) for r in rows])
    frac_s = np.mean([bool(r["agrees_with_sticking"]) for r in rows])
    extra = (
        f", with the sticking criterion {frac_s:.0%}"
        if all(r.get("model") == "dry" and float(r["delta"]) <= 1e-4 for r in rows)
        else ""
    )
    ax.set_title(f"{label}\nsliding theory agrees in {frac:.0%} of {len(rows)} cells{extra}", fontsize=10)
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
