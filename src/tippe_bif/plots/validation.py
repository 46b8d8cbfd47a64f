"""Validation of the averaged dynamics against full simulations: the motions over the phase portrait, and
Θ, c, E, L against time.

Data product (`tippe_bif.study.products.validation`): ``products/validation/<model>_lam<λ>.json`` (model,
model_title, lam, eps, number of starts, the portrait product drawn behind) and ``.npz`` with, per start k
(1-based), ``s<k>_<name>`` for the names in `SERIES_KEYS` (the full motion sampled once per nutation period:
``t_full, W_full, theta_full, c_full, E_full, L_full``; the raw nutation angle: ``t_raw, theta_raw``; the averaged
solution: ``t_avg, W_avg, theta_avg, c_avg, E_avg, L_avg``; the averaged solution with the O(c²) drift of (W, Θ),
on the same times: ``W_avg2, theta_avg2, c_avg2``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from tippe_bif.plots._common import TIME_LABEL, _finite_runs, _model_title
from tippe_bif.plots.portraits import phase_portrait, portrait_arguments
from tippe_bif.stored import VALIDATION_SERIES_KEYS as SERIES_KEYS
from tippe_bif.stored import ProductFolder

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
    second: Mapping[str, np.ndarray] | None = None,
    second_label="averaged, O(c²) drift",
    figsize=None,
    time_unit_s: float | None = None,
) -> Figure:
    """Small multiples, one panel per series (Θ(t), c(t), E(t), L(t), ...), sharing the time axis.

    series      name -> values of the full simulation at times t (thin line)
    averaged    name -> values of the averaged solution at times t_averaged (default t), drawn over it (thick
                dashed); names absent from `series` get their own panel
    time_unit_s the time unit T in seconds of a physical top: a second time axis in seconds on the top panel
    second      name -> values of a second averaged solution at times t_averaged (dotted), e.g. the run with the
                O(c²) drift
    """
    averaged = dict(averaged or {})
    second = {k: v for k, v in (second or {}).items() if np.isfinite(np.asarray(v, dtype=float)).any()}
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
        if name in second:
            for _f, idx in _finite_runs(ta, second[name]):
                ax.plot(ta[idx], np.asarray(second[name], float)[idx], color="#CC79A7", lw=1.6, ls=(0, (1, 1.5)))
        ax.set_ylabel(labels.get(name, name), fontsize=8)
        ax.tick_params(labelsize=8)
        ax.set_xlabel(TIME_LABEL)
        ax.label_outer()
    if time_unit_s:
        T = float(time_unit_s)
        top = axes[0].secondary_xaxis("top", functions=(lambda tau: tau * T, lambda sec: sec / T))
        top.set_xlabel("time t (s)", fontsize=8)
        top.tick_params(labelsize=8)
    handles = []
    if series:
        handles.append(Line2D([], [], color="#0072B2", lw=0.7, label=full_label))
    if averaged:
        handles.append(Line2D([], [], color="black", lw=1.8, ls=(0, (5, 2)), label=averaged_label))
    if second:
        handles.append(Line2D([], [], color="#CC79A7", lw=1.6, ls=(0, (1, 1.5)), label=second_label))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _series(products: ProductFolder, name: str) -> tuple[dict[str, Any], list[dict[str, np.ndarray]]]:
    meta = products.json(name)
    arrays = products.arrays(name)
    series = [{key: arrays[f"s{k}_{key}"] for key in SERIES_KEYS} for k in range(1, int(meta["starts"]) + 1)]
    return meta, series


def render_overlay(products: ProductFolder, *, product: str) -> Figure:
    """The full motions projected on (W, Θ) over the phase portrait, with the averaged solutions."""
    meta, series = _series(products, product)
    # no legend of the portrait's own: the figure's fixed layout then leaves no room for one beside the axes, and
    # the legend of the runs goes inside
    fig = phase_portrait(None, meta["model"], **portrait_arguments(products, meta["portrait"]), legend=False)
    ax = fig.axes[0]
    runs = (  # suffix of the series, colour, width, dashes, legend label
        ("full", "#D55E00", 1.2, "-", f"full equations (ε = {meta['eps']:g})"),
        ("avg", "black", 1.5, (0, (4, 2)), "averaged equations"),
        ("avg2", "#CC79A7", 1.5, (0, (1, 1.5)), "averaged, O(c²) drift"),
    )
    for k, s in enumerate(series):
        for suffix, color, lw, ls, label in runs:
            W, theta = s[f"W_{suffix}"], s[f"theta_{suffix}"]
            ok = np.isfinite(W) & np.isfinite(theta)
            if ok.any():
                ax.plot(W[ok], theta[ok], color=color, lw=lw, ls=ls, label=label if k == 0 else None)
        ax.plot([s["W_full"][0]], [s["theta_full"][0]], "o", color="#D55E00", ms=4)
        stops = meta.get("stops") or []
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        first = np.isfinite(s["W_avg"]) & np.isfinite(s["theta_avg"])
        first &= (s["W_avg"] >= x0) & (s["W_avg"] <= x1) & (s["theta_avg"] >= y0) & (s["theta_avg"] <= y1)
        if k < len(stops) and first.any():  # the last point drawn: runs to the vertical leave the window first
            _annotate_end(ax, s["W_avg"][first][-1], s["theta_avg"][first][-1], stops[k].get("averaged", ""), k + 1)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    return fig


def _short_reason(reason: str) -> str:
    """A stop reason of validation.csv in words short enough for a figure ("" for a run that reached its end)."""
    if reason.startswith("reached end") or not reason:
        return ""
    if "sin(Theta) = 0" in reason:
        return "reaches the vertical,\nwhere the theory stops"
    if "sliding set" in reason:
        return "rests on sliding set U = 0"
    if "second-order" in reason:
        return "O(c²) drift invalid: c ω0 > |U|/2"
    return reason.split(":")[0].strip()


def _annotate_end(ax, W, theta, reason: str, start: int) -> None:
    """Mark where an averaged run ended early, and why (the words of validation.csv's stop_avg)."""
    why = _short_reason(reason)
    if not why:
        return
    ax.plot([W], [theta], marker="x", color="black", ms=6, mew=1.5, zorder=6)
    note = ax.annotate(
        f"averaged run {start}:\n{why}",
        (W, theta),
        xytext=(6 if W > 0 else -6, (10 + 11 * (start - 1)) * (1 if theta < 2.5 else -1)),
        textcoords="offset points",
        ha="left" if W > 0 else "right",  # away from the middle, where the runs of the other sign end
        arrowprops={"arrowstyle": "-", "color": "0.5", "lw": 0.6},
        fontsize=6.5,
        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.6", "alpha": 0.85},
        zorder=7,
    )
    note.set_in_layout(False)  # a label must not shrink the axes


def render_time_series(products: ProductFolder, *, product: str, start: int) -> Figure:
    """ϑ itself (the nutation seen in full) against the slow quantities, for start `start` (1-based)."""
    meta, series = _series(products, product)
    s = series[start - 1]
    t_raw, slow_t = s["t_raw"], s["t_full"]

    def on_raw(name):
        y = np.asarray(s[name], dtype=float)
        ok = np.isfinite(y)
        if ok.sum() < 2:
            return np.full(len(t_raw), np.nan)
        inside = (t_raw >= slow_t[ok][0]) & (t_raw <= slow_t[ok][-1])
        return np.where(inside, np.interp(t_raw, slow_t[ok], y[ok]), np.nan)

    L0 = float(s["L_avg"][0])
    full = {"theta": s["theta_raw"], "c": on_raw("c_full"), "E": on_raw("E_full"), "L": on_raw("L_full") - L0}
    avg = {"theta": s["theta_avg"], "c": s["c_avg"], "E": s["E_avg"], "L": s["L_avg"] - L0}
    second = {"theta": s["theta_avg2"], "c": s["c_avg2"]}
    return time_series(
        t_raw,
        full,
        averaged=avg,
        second=second,
        averaged_label="averaged (zero-amplitude drift)",
        t_averaged=s["t_avg"],
        labels={"theta": "ϑ, Θ (rad)", "L": "L − L(0)"},
        title=f"{_model_title(meta['model'], meta['model_title'])}, λ = {meta['lam']:g}, start {start}",
        time_unit_s=meta.get("time_unit_s"),
    )
