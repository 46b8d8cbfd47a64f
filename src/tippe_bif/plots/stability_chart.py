"""The (λ, L) stability chart of the rolling family and how the nutation boundaries move with λ.

Data products (`tippe_bif.study.products.stability_chart`), under ``products/stability_chart/``:
``<model>.json``: model, model_title, conserves_jellett, lam_range, top, ``loci`` [{label, lam[], L[]}],
``points`` [{label, lam, L}] (codimension-2 points), ``thresholds`` [{lam, L_upright, L_inverted, note}] (the
vertical states' thresholds from the full equations, as Jellett values); ``<model>_family.json``: model,
model_title, window, top, ``family`` [{lam, boundaries: [curve documents]}].
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from tippe_bif.curve import curves_from_docs
from tippe_bif.plots._common import (
    _EXTRA_COLORS,
    DEFAULT_WINDOW,
    L_LABEL,
    LAMBDA_LABEL,
    THETA_LABEL,
    W_LABEL,
    _finite_point,
    _finite_runs,
    _get,
    _model_title,
    _params_text,
)
from tippe_bif.stored import ProductFolder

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
            ls = [(0, (6, 1.5, 1.5, 1.5)), (0, (3, 1)), (0, (8, 2))][(n - 1) % 3]  # type: ignore[assignment]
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


def boundary_family(
    family, *, model, window=DEFAULT_WINDOW, alpha=None, mu=None, rho=None, model_title=None, figsize=(6.4, 4.6)
) -> Figure:
    """How the nutation boundaries move with λ: family = [(λ, branches)], one colour per λ (viridis)."""
    import matplotlib
    from matplotlib import cm, colors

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
        f"nutation boundaries dc/dτ = 0 as λ varies, {_model_title(model, model_title)} friction\n({par})", fontsize=10
    )
    return fig


REGION_TEXT = {
    (False, False): "upright stable",
    (True, False): "neither vertical\nstate stable",
    (True, True): "upright unstable,\ninverted stable",
    (False, True): "both vertical\nstates stable",
}

LOCUS_LABELS = {
    "BP0": "BP Θ = 0 (meets upright spinning)",
    "BPpi": "BP Θ = π (meets inverted spinning)",
    "LP": "LP (fold)",
    "HB": "HB (nutation stability changes)",
}


def chart_regions(thr_rows: Sequence[Mapping], lam_range, L_range, n_L: int = 80) -> list[dict]:
    """Labels of the regions of the (λ, L) plane cut out by the vertical thresholds (as Jellett values).

    Upright spinning with Jellett constant L is unstable above L_upright(λ), inverted spinning stable above
    L_inverted(λ) (no threshold: upright always stable, inverted never).  Each region that occupies the
    view gets its label at the sampled point farthest from the other regions.
    """
    rows = [r for r in thr_rows if "failed" not in (r.get("note") or "")]
    if not rows:
        return []
    lam = np.array([r["lam"] for r in rows], float)
    Lu = np.array([np.nan if r["L_upright"] is None else r["L_upright"] for r in rows], float)
    Li = np.array([np.nan if r["L_inverted"] is None else r["L_inverted"] for r in rows], float)
    Ls = np.linspace(L_range[0], L_range[1], n_L)[1:-1]
    LL, KK = np.meshgrid(Ls, np.arange(len(lam)))
    up_unstable = np.isfinite(Lu[KK]) & (LL > Lu[KK])
    inv_stable = np.isfinite(Li[KK]) & (LL > Li[KK])
    x = (lam[KK] - lam_range[0]) / (lam_range[1] - lam_range[0])
    y = (LL - L_range[0]) / (L_range[1] - L_range[0])
    out = []
    for key, text in REGION_TEXT.items():
        mine = (up_unstable == key[0]) & (inv_stable == key[1])
        if mine.sum() < 20:
            continue
        others = ~mine
        px, py, ox, oy = x[mine], y[mine], x[others], y[others]
        # distance to the other regions and to the frame (a label must not sit on the axes)
        d = np.minimum.reduce([px, 1 - px, py, 1 - py]) * 1.5
        if ox.size:
            d = np.minimum(
                d, np.sqrt(np.min((px[:, None] - ox[None, :]) ** 2 + (py[:, None] - oy[None, :]) ** 2, axis=1))
            )
        k = int(np.argmax(d))
        out.append({"text": text, "lam": float(lam[KK[mine][k]]), "L": float(LL[mine][k])})
    return out


def chart_L_top(loci: Sequence[Mapping]) -> float:
    """Upper L of the chart: the loci run off to L ~ W_max near the ends of the inversion window, so show
    the part where they are close together (twice the smallest L of each locus, at least 6)."""
    top = 3.0
    for lc in loci:
        L = np.asarray(lc["L"], float)
        L = L[np.isfinite(L)]
        if L.size:
            top = max(top, float(np.min(L)) * 2.0)
    return float(max(6.0, math.ceil(top)))


def _array(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def render_chart(products: ProductFolder, *, product: str) -> Figure:
    """The stability chart of one model from its stored product."""
    meta = products.json(product)
    lam_range = tuple(meta["lam_range"])
    thr_rows = meta["thresholds"]
    conserves = bool(meta["conserves_jellett"])
    shown = []
    for lc in meta["loci"]:
        L = _array(lc["L"])
        if np.isfinite(L).any() and np.nanmax(L) > 0:
            shown.append(dict(label=LOCUS_LABELS.get(lc["label"], lc["label"]), lam=_array(lc["lam"]), L=L))
    thr = {
        s: (
            np.array([r["lam"] for r in thr_rows if r[f"L_{s}"] is not None], float),
            np.array([r[f"L_{s}"] for r in thr_rows if r[f"L_{s}"] is not None], float),
        )
        for s in ("upright", "inverted")
    }
    markers: dict | None = thr
    if not conserves:
        shown = [dict(label=f"{s} threshold (full equations)", lam=x, L=y) for s, (x, y) in thr.items() if len(x)]
        markers = None
    pts = [dict(label=p["label"], lam=p["lam"], L=p["L"]) for p in meta["points"] if p["L"] > 0]
    L_top = chart_L_top(shown)
    top = meta["top"]
    title = (
        f"{_model_title(meta['model'], meta['model_title'])} friction: "
        + ("stability chart, W > 0\n" if conserves else "vertical states, L = λn(1 ∓ α)\n")
        + f"(α = {top['alpha']:g}, μ = {top['mu']:g}, ρ = {top['rho']:g})"
    )
    return stability_chart(
        shown,
        points=pts,
        regions=chart_regions(thr_rows, lam_range, (0.0, L_top)),
        lam_range=lam_range,
        L_range=(0.0, L_top),
        **top,
        title=title,
        thresholds=markers,
    )


def render_boundary_family(products: ProductFolder, *, product: str) -> Figure:
    """The nutation boundaries at a few λ across the range, from the stored family product."""
    meta = products.json(product)
    family = [(entry["lam"], curves_from_docs(entry["boundaries"])) for entry in meta["family"]]
    return boundary_family(
        family, model=meta["model"], window=tuple(meta["window"]), model_title=meta["model_title"], **meta["top"]
    )
