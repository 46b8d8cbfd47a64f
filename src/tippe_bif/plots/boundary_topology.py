"""How the nutation boundaries change topology as λ varies: lobe tips and transitions in the (λ, Θ) plane, and
the boundaries themselves at each transition.

Data product (`tippe_bif.study.products.boundary_topology`): ``products/boundary_topology/<model>.json`` with the
model, its title, the λ range, the window, the top, the amplitude measure and

* ``transitions``: [{lam, W, theta, kind ("saddle" | "extremum"), residual, growth_lam_sign}];
* ``tip_curves``: [{lam, W, theta (arrays), stop_reasons, closed, transitions (indices into the arrays)}];
* ``boundaries``: [{lam, curves (stored curve documents of the nutation boundaries at that λ)}], at every
  distinct transition λ* and at λ* ± a step;
* ``failed_seeds``: [{W, theta, lam, reason}], tip-curve seeds the continuation could not start from.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import SimpleNamespace

import numpy as np
from matplotlib.figure import Figure

from tippe_bif.curve import curves_from_docs
from tippe_bif.plots._common import (
    LAMBDA_LABEL,
    THETA_LABEL,
    W_LABEL,
    _finite_runs,
    _get,
    _model_color,
    _model_title,
    _params_text,
)
from tippe_bif.stored import ProductFolder


def boundary_topology(
    topology,
    boundaries_at: Mapping[float, Sequence],
    *,
    zoom_half_width=(0.9, 0.6),
    alpha=None,
    mu=None,
    rho=None,
    figsize=None,
) -> Figure:
    """How the nutation boundaries change topology with λ, for one law.

    topology       an object with `model`, `lam_range`, `tip_curves` (each with arrays `lam`, `W`, `theta`) and
                   `transitions` (each with `lam`, `W`, `theta`, `kind`), e.g. tippe_bif.boundary_topology(...)
    boundaries_at  λ -> nutation boundary branches (with arrays `W`, `theta`) at that λ; for every distinct
                   transition λ* the caller passes λ* itself and, optionally, λ* ± Δ (drawn thin, grey / dashed)

    Top: the lobe tips (extrema of Θ along a boundary) in the (λ, Θ) plane, continued in λ, with the transitions
    (stars).  A tip at W and its mirror image at −W share (λ, Θ), so each curve carries both.  Below: for each
    distinct λ*, the boundaries near the transition points, at λ* (black) and at the λ* ± Δ passed.
    """
    model = _get(topology, "model")
    transitions = list(_get(topology, "transitions", []))
    lam_stars = sorted({round(float(t.lam), 9) for t in transitions})
    n_low = max(len(lam_stars), 1)
    fig = Figure(figsize=figsize or (max(6.4, 3.0 * n_low), 6.6), layout="constrained")
    gs = fig.add_gridspec(2, n_low, height_ratios=(1.15, 1.0))
    ax = fig.add_subplot(gs[0, :])
    color = _model_color(model, 0)
    for k, curve in enumerate(_get(topology, "tip_curves", [])):
        lam, th = np.asarray(curve.lam, float), np.asarray(curve.theta, float)
        for _f, idx in _finite_runs(lam, th):
            ax.plot(
                lam[idx],
                th[idx],
                color=color,
                lw=1.3,
                label="lobe tips (Θ extrema along a boundary)" if k == 0 else None,
            )
    for j, lam_star in enumerate(lam_stars):
        here = [t for t in transitions if abs(t.lam - lam_star) < 1e-8]
        ax.plot(
            [t.lam for t in here],
            [t.theta for t in here],
            "*",
            color="black",
            ms=11,
            zorder=5,
            label="transition g = ∇g = 0" if j == 0 else None,
        )
        ax.axvline(lam_star, color="0.6", lw=0.6, ls=":", zorder=1)
        W_txt = ", ".join(f"{t.W:+.3f}" for t in sorted(here, key=lambda t: t.W))
        lo_r, hi_r = _get(topology, "lam_range", (None, None))
        right_half = lo_r is not None and lam_star > 0.5 * (lo_r + hi_r)
        ax.annotate(
            f"λ* = {lam_star:.6f}\n{here[0].kind}, W = {W_txt}",
            (lam_star, here[0].theta),
            xytext=(-8 if right_half else 8, -20),
            textcoords="offset points",
            ha="right" if right_half else "left",
            fontsize=7,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85},
        )
    lo, hi = _get(topology, "lam_range", (None, None))
    if lo is not None:
        ax.set_xlim(lo, hi)
    ax.set_ylim(0, np.pi)
    ax.set_xlabel(LAMBDA_LABEL)
    ax.set_ylabel(THETA_LABEL)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    par = _params_text(alpha, mu, rho)
    ax.set_title(
        f"topology of the nutation boundaries in λ, {_model_title(model, _get(topology, 'model_title'))} friction"
        + (f"\n({par})" if par else ""),
        fontsize=10,
    )
    if not lam_stars:
        ax.text(0.5, 0.5, "no transition in this λ range", transform=ax.transAxes, ha="center", fontsize=9)
    for j, lam_star in enumerate(lam_stars):
        sub = fig.add_subplot(gs[1, j])
        here = [t for t in transitions if abs(t.lam - lam_star) < 1e-8]
        W_c = 0.0 if len(here) > 1 else here[0].W
        th_mid = float(np.mean([t.theta for t in here]))
        hw_W = max(zoom_half_width[0], max(abs(t.W - W_c) for t in here) + 0.3)
        others = sorted(lam for lam in boundaries_at if abs(lam - lam_star) > 1e-12 and abs(lam - lam_star) < 0.2)
        for lam_side in others:
            colour, dash = ("0.55", (0, (4, 2))) if lam_side < lam_star else ("#CC79A7", "-")
            _draw_plain(sub, boundaries_at[lam_side], color=colour, lw=0.9, ls=dash, label=f"λ = {lam_side:.4g}")
        key = min(boundaries_at, key=lambda lam: abs(lam - lam_star)) if boundaries_at else None
        if key is not None and abs(key - lam_star) < 1e-8:
            _draw_plain(sub, boundaries_at[key], color="black", lw=1.2, ls="-", label="λ = λ*")
        sub.plot([t.W for t in here], [t.theta for t in here], "*", color="black", ms=9, zorder=5)
        sub.set_xlim(W_c - hw_W, W_c + hw_W)
        sub.set_ylim(max(0.0, th_mid - zoom_half_width[1]), min(np.pi, th_mid + zoom_half_width[1]))
        sub.set_xlabel(W_LABEL, fontsize=8)
        sub.set_ylabel(THETA_LABEL, fontsize=8)
        sub.tick_params(labelsize=7)
        sub.set_title(f"boundaries at λ* = {lam_star:.6f}", fontsize=8)
        sub.legend(loc="lower right", fontsize=6, framealpha=0.9)
    return fig


def _draw_plain(ax, branches, *, color, lw, ls, label):
    """Curves with arrays W, theta, split at non-finite points; one legend entry for all of them."""
    first = True
    for br in branches:
        W, th = np.asarray(br.W, float), np.asarray(br.theta, float)
        for _f, idx in _finite_runs(W, th):
            ax.plot(W[idx], th[idx], color=color, lw=lw, ls=ls, label=label if first else None)
            first = False


def render_topology(products: ProductFolder, *, product: str) -> Figure:
    """The boundary-topology figure of one law from its stored product."""
    doc = products.json(product)
    topology = SimpleNamespace(
        model=doc["model"],
        model_title=doc.get("model_title"),
        lam_range=tuple(doc["lam_range"]),
        transitions=[SimpleNamespace(**t) for t in doc["transitions"]],
        tip_curves=[
            SimpleNamespace(**{k: np.asarray(c[k], dtype=float) for k in ("lam", "W", "theta")})
            for c in doc["tip_curves"]
        ],
    )
    boundaries_at = {float(b["lam"]): curves_from_docs(b["curves"]) for b in doc["boundaries"]}
    top = doc.get("top", {})
    return boundary_topology(topology, boundaries_at, alpha=top.get("alpha"), mu=top.get("mu"), rho=top.get("rho"))
