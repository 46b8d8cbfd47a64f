"""Figures of the friction-models comparison: the exact Contensou law against its Pade approximation.

Data products: ``products/friction_models/`` of `tippe_bif.study.products.friction_models`.  The figure functions
take plain data (dicts of numpy arrays, branch objects or dicts with W and theta), draw on a
`matplotlib.figure.Figure` made without pyplot and return it; the ``render_*`` functions read the stored products.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from tippe_bif.plots._common import _get
from tippe_bif.stored import ProductFolder

W_LABEL = "precession rate W"
THETA_LABEL = "nutation angle Θ (rad)"
EXACT_COLOR, PADE_COLOR = "#CC79A7", "#009E73"  # exact: reddish purple; Pade: the Contensou green of the other figures
AMPLITUDE_COLORS = ("#000000", "#0072B2", "#E69F00", "#56B4E9")


def friction_law_figure(curves: Mapping[str, np.ndarray]) -> Figure:
    """f(s), m(s) exact and Pade (left) and the relative errors of the Pade forms (right), s on a log axis."""
    s = curves["s"]
    fig = Figure(figsize=(10.5, 4.0), layout="constrained")
    ax, ax_err = fig.subplots(1, 2)
    ax.plot(s, curves["f_exact"], color=EXACT_COLOR, lw=1.8, label="f exact (Hertz disc)")
    ax.plot(s, curves["f_pade"], color=EXACT_COLOR, lw=1.4, ls="--", label="f Padé")
    ax.plot(s, curves["m_exact"], color="#0072B2", lw=1.8, label="m exact")
    ax.plot(s, curves["m_pade"], color="#0072B2", lw=1.4, ls="--", label="m Padé")
    ax.plot(s, 1 / (5 * s), color="0.6", lw=0.8, ls=":", label="1/(5s)")
    for a in (ax, ax_err):
        a.set_xscale("log")
        a.axvline(1.0, color="0.5", lw=0.7)
        a.set_xlabel("slip ratio s = |v| / (σ|ω|)")
        a.set_xlim(s.min(), s.max())
        a.grid(True, which="major", color="0.9", lw=0.6)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("force f, pivot torque m (per μN, μNσ)")
    ax.legend(loc="center right", fontsize=8, frameon=False)
    ax.text(0.93, 1.0, "rim: s = 1", fontsize=8, color="0.4", ha="right", va="top")
    ax.set_title("Coulomb–Contensou law on a Hertz disc", fontsize=10)
    for key, color, name in (("f_rel_error", EXACT_COLOR, "f"), ("m_rel_error", "#0072B2", "m")):
        err = 100 * curves[key]
        ax_err.plot(s, err, color=color, lw=1.6, label=f"{name}: (Padé − exact)/exact")
        i = int(np.argmin(err))
        ax_err.plot(s[i], err[i], "o", color=color, ms=4)
        ax_err.annotate(
            f"{err[i]:.1f} % at s = {s[i]:.2f}",
            (s[i], err[i]),
            xytext=(8, -4 if name == "m" else 6),
            textcoords="offset points",
            fontsize=8,
            color=color,
        )
    ax_err.set_ylabel("relative error of the Padé form (%)")
    ax_err.set_ylim(-55, 5)
    ax_err.legend(loc="lower left", fontsize=8, frameon=False)
    ax_err.set_title("what the Padé approximation misses", fontsize=10)
    return fig


def _window_axes(ax, window):
    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])


def drift_comparison_figure(maps: Sequence[Mapping], window, curves: Sequence[Mapping] | None = None) -> Figure:
    """Two rows over λ: the drift-speed ratio |Pade| / |exact| and the angle from the exact to the Pade drift.

    maps: per λ a dict with "lam", 2-D "W", "theta", "ratio", "angle_deg", "slip_ratio".  curves: per λ a dict with
    "lam" and "no_slip" (list of (W, theta) arrays) drawn in black.
    """
    n = len(maps)
    fig = Figure(figsize=(3.0 * n + 1.2, 6.0), layout="constrained")
    axes = np.atleast_2d(fig.subplots(2, n, sharex=True, sharey=True).reshape(2, n))
    ratio_norm = dict(vmin=0.6, vmax=1.0)
    angle_lim = max(1.0, float(np.nanmax([np.nanpercentile(np.abs(m["angle_deg"]), 99.5) for m in maps])))
    im_r = im_a = None
    for j, m in enumerate(maps):
        W, T = m["W"], m["theta"]
        im_r = axes[0, j].pcolormesh(W, T, m["ratio"], cmap="viridis", shading="auto", rasterized=True, **ratio_norm)
        im_a = axes[1, j].pcolormesh(
            W, T, m["angle_deg"], cmap="RdBu_r", shading="auto", vmin=-angle_lim, vmax=angle_lim, rasterized=True
        )
        for i in range(2):
            ax = axes[i, j]
            with np.errstate(invalid="ignore"):
                ax.contour(W, T, m["slip_ratio"], levels=[1.0], colors="white" if i == 0 else "0.3", linewidths=0.8)
            if curves is not None:
                for w, t in curves[j]["no_slip"]:
                    ax.plot(w, t, color="black", lw=0.9, ls=(0, (6, 1.5, 1.5, 1.5)))
            _window_axes(ax, window)
        axes[0, j].set_title(f"λ = {m['lam']:g}", fontsize=10)
        axes[1, j].set_xlabel(W_LABEL)
    for i in range(2):
        axes[i, 0].set_ylabel(THETA_LABEL)
    if im_r is not None and im_a is not None:  # at least one λ drawn
        fig.colorbar(im_r, ax=axes[0, :], label="|drift Padé| / |drift exact|", shrink=0.9)
        fig.colorbar(im_a, ax=axes[1, :], label="angle exact → Padé drift (°)", shrink=0.9)
    handles = [
        Line2D([], [], color="black", lw=0.9, ls=(0, (6, 1.5, 1.5, 1.5)), label="no-slip curve U = 0"),
        Line2D(
            [],
            [],
            color="0.3",
            lw=0.8,
            label="rim s = 1 (white in the top row; inside it the instantaneous centre is in the disc)",
        ),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8, frameon=False)
    fig.suptitle("Averaged drift of (W, Θ): Padé against exact Contensou friction", fontsize=11)
    return fig


def boundary_shift_figure(panels: Sequence[Mapping], window) -> Figure:
    """Nutation boundaries of both laws per λ (exact solid, Pade dashed), with the no-slip curve.

    panels: per λ a dict with "lam", "exact" and "pade" (lists of branches with W, theta), "no_slip" (list of
    (W, theta) arrays) and "shift_max" (largest distance between the two sets of curves).
    """
    n = len(panels)
    fig = Figure(figsize=(3.0 * n, 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n, sharey=True))
    for ax, p in zip(axes, panels):
        for w, t in p["no_slip"]:
            ax.plot(w, t, color="0.55", lw=0.8, ls=(0, (6, 1.5, 1.5, 1.5)))
        for b in p["pade"]:
            ax.plot(_get(b, "W"), _get(b, "theta"), color=PADE_COLOR, lw=2.2, alpha=0.8)
        for b in p["exact"]:
            ax.plot(_get(b, "W"), _get(b, "theta"), color="black", lw=0.9, ls=(0, (4, 2)))
        _window_axes(ax, window)
        ax.set_title(f"λ = {p['lam']:g}: shift ≤ {p['shift_max']:.3f}", fontsize=10)
        ax.set_xlabel(W_LABEL)
    axes[0].set_ylabel(THETA_LABEL)
    handles = [
        Line2D([], [], color=PADE_COLOR, lw=2.2, alpha=0.8, label="nutation boundary, Padé"),
        Line2D([], [], color="black", lw=0.9, ls=(0, (4, 2)), label="nutation boundary, exact"),
        Line2D([], [], color="0.55", lw=0.8, ls=(0, (6, 1.5, 1.5, 1.5)), label="no-slip curve"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    return fig


def spin_decay_figure(panels: Sequence[Mapping]) -> Figure:
    """dL/dτ / ε along the no-slip curve against Θ, per λ: exact (solid) and Pade (dashed), per amplitude c.

    panels: per λ a dict with "lam" and the columns of `spin_decay_on_no_slip_curve` ("theta", "c",
    "L_rate_exact", "L_rate_pade").
    """
    n = len(panels)
    fig = Figure(figsize=(3.0 * n, 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n, sharey=True))
    amplitudes = sorted({float(c) for p in panels for c in p["c"]})
    for ax, p in zip(axes, panels):
        for k, c in enumerate(amplitudes):
            sel = np.asarray(p["c"]) == c
            color = AMPLITUDE_COLORS[k % len(AMPLITUDE_COLORS)]
            ax.plot(p["theta"][sel], p["L_rate_exact"][sel], color=color, lw=1.6)
            ax.plot(p["theta"][sel], p["L_rate_pade"][sel], color=color, lw=1.2, ls="--")
        ax.set_title(f"λ = {p['lam']:g}", fontsize=10)
        ax.set_xlabel(THETA_LABEL)
        ax.axhline(0.0, color="0.8", lw=0.6)
        ax.grid(True, color="0.92", lw=0.5)
    axes[0].set_ylabel("dL/dτ / ε on the no-slip curve (W > 0)")
    handles = [
        Line2D([], [], color="black", lw=1.6, label="exact"),
        Line2D([], [], color="black", lw=1.2, ls="--", label="Padé"),
    ]
    handles += [
        Line2D([], [], color=AMPLITUDE_COLORS[k % len(AMPLITUDE_COLORS)], lw=3, label=f"nutation amplitude c = {c:g}")
        for k, c in enumerate(amplitudes)
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.suptitle("Spin decay on the no-slip curve: equal at c = 0, Padé slower at finite amplitude", fontsize=11)
    return fig


# ------------------------------------------------------------------------------------------ renderers
def _no_slip(arrays) -> list:
    w, t = arrays["no_slip_W"], arrays["no_slip_theta"]
    return [(w, t), (-w, t)]  # U = 0 is symmetric under W -> -W


def render_law_comparison(products: ProductFolder) -> Figure:
    return friction_law_figure(products.arrays("friction_models/law_curves"))


def render_drift_comparison(products: ProductFolder, *, lams, slugs, window) -> Figure:
    maps, curves = [], []
    for lam, slug in zip(lams, slugs):
        a = products.arrays(f"friction_models/lam{slug}")
        maps.append({**a, "lam": lam})
        curves.append({"lam": lam, "no_slip": _no_slip(a)})
    return drift_comparison_figure(maps, window, curves)


def render_boundary_shift(products: ProductFolder, *, lams, slugs, window) -> Figure:
    panels = []
    for lam, slug in zip(lams, slugs):
        b = products.json(f"friction_models/lam{slug}_boundaries")
        a = products.arrays(f"friction_models/lam{slug}")
        as_arrays = {
            law: [{k: np.asarray(br[k], dtype=float) for k in ("W", "theta")} for br in b[law]]
            for law in ("exact", "pade")
        }
        panels.append({"lam": lam, **as_arrays, "no_slip": _no_slip(a), "shift_max": b["shift_max"]})
    return boundary_shift_figure(panels, window)


def render_spin_decay(products: ProductFolder, *, lams, slugs) -> Figure:
    panels = []
    for lam, slug in zip(lams, slugs):
        a = products.arrays(f"friction_models/lam{slug}")
        panels.append({"lam": lam, **{k[len("spin_decay_") :]: v for k, v in a.items() if k.startswith("spin_decay_")}})
    return spin_decay_figure(panels)


__all__ = [
    "friction_law_figure",
    "drift_comparison_figure",
    "boundary_shift_figure",
    "spin_decay_figure",
    "render_law_comparison",
    "render_drift_comparison",
    "render_boundary_shift",
    "render_spin_decay",
]
