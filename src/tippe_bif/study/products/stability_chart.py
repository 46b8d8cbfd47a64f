"""The (λ, L) stability chart of the rolling family and the vertical thresholds (item ``stability_chart``, scope model).

Tables ``stability_chart`` (loci of special points continued in (λ, L)), ``stability_chart_points``
(codimension-2 points), ``vertical_thresholds`` (the full equations' stability thresholds of upright and
inverted spinning at each λ of lambda_range, also as Jellett values) and ``nutation_family`` (the nutation
boundaries at 7 values of λ across the range).  Figures ``stability_chart_<model>`` and
``nutation_boundaries_vs_lam_<model>``, drawn from ``products/stability_chart/<model>.json`` and
``<model>_family.json`` (format: `tippe_bif.plots.stability_chart`).  Work units: one threshold scan per λ, the
loci per model, the nutation boundaries per family λ.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tippe_bif.analysis.stability_chart import stability_chart
from tippe_bif.analysis.vertical import vertical_thresholds
from tippe_bif.curve_tables import finite, finite_or_none, locus_doc, locus_rows
from tippe_bif.execution import Unit
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput, needs_range, with_range
from tippe_bif.study.products._common import (
    has_pivot_torque,
    model_title,
    top_keywords,
    with_continuation,
)
from tippe_bif.study.products.portraits import boundaries_of, boundaries_unit
from tippe_bif.study.spec import StudySpec as Study

FAMILY_SIZE = 7  # values of λ at which the nutation boundaries are drawn across the range


# ------------------------------------------------------------------------------------------ work units
def vertical_threshold_scan(model: str, *, lam: float, alpha: float, mu: float, rho: float, eps: float) -> dict:
    """WORK UNIT: the vertical states' threshold spins at one λ, or {"failed": message} on a local failure."""
    from tippe_bif.interrupt import interrupt_pending

    try:
        th = vertical_thresholds(model, lam=lam, alpha=alpha, mu=mu, rho=rho, eps=eps)
    except (ValueError, RuntimeError, ArithmeticError) as exc:  # local failure: recorded, not fatal
        if interrupt_pending():  # Ctrl-C that a library turned into another exception
            raise KeyboardInterrupt from exc
        return {"failed": f"vertical_thresholds failed: {type(exc).__name__}: {exc}"}
    return {state: (None if th.get(state) is None else float(th[state])) for state in ("upright", "inverted")}


def chart_loci(
    model: str, *, lam_range: list, alpha: float, mu: float, rho: float, amplitude: str, continuation=None
) -> dict:
    """WORK UNIT: the loci of the rolling family's special points in (λ, L) and the codimension-2 points."""
    loci, points = stability_chart(
        model, lam_range=tuple(lam_range), alpha=alpha, mu=mu, rho=rho, amplitude=amplitude, continuation=continuation
    )
    arrays = ("lam", "L", "W", "theta")
    return {
        "loci": [locus_doc(lc) for lc in loci],
        "points": [{"label": p.label, "note": p.note, **{a: getattr(p, a) for a in arrays}} for p in points],
    }


def _threshold_unit(study: Study, model: str, lam: float) -> Unit:
    study.top_parameters(lam, model)
    kwargs = {"model": model, "lam": lam, **top_keywords(study), "eps": study.top.eps_for(model)}
    return Unit(vertical_threshold_scan, kwargs, label=f"vertical thresholds ({model}, lam={lam:g})")


def _loci_unit(study: Study, model: str) -> Unit:
    lr = study.lambda_range
    assert lr is not None
    kwargs = {
        "model": model,
        "lam_range": [lr.min, lr.max],
        **top_keywords(study),
        "amplitude": study.numerics.amplitude,
    }
    return Unit(chart_loci, with_continuation(kwargs, study), label=f"stability chart loci ({model})")


def _family_lams(study: Study) -> list[float]:
    lr = study.lambda_range
    assert lr is not None
    return [float(v) for v in np.linspace(lr.min, lr.max, FAMILY_SIZE)]


def units_stability_chart(study: Study, model: str, lam: None = None) -> list[Unit]:
    units = [_threshold_unit(study, model, lam_k) for lam_k in study.range_lambdas()]
    if not has_pivot_torque(model):
        units.append(_loci_unit(study, model))
    return units + [boundaries_unit(study, model, lm) for lm in _family_lams(study)]


# ------------------------------------------------------------------------------------------ the task
def _jellett_of_vertical(state: str, lam: float, alpha: float, n: float | None) -> float | None:
    """Jellett's L of vertical spinning at spin n: lam n (1 - alpha) upright, lam n (1 + alpha) inverted."""
    if n is None or not finite(n):
        return None
    return lam * n * ((1 - alpha) if state == "upright" else (1 + alpha))


def task_stability_chart(study: Study, model: str, lam: None, results: Results) -> TaskOutput:
    """The (λ, L) chart of the rolling family's special points, and the vertical thresholds on the λ grid."""
    lr = study.lambda_range
    assert lr is not None
    alpha = study.top.alpha
    physical = study.top.physical_top()
    thr_rows: list[dict[str, Any]] = []
    notes: list[str] = []
    failed: list[str] = []
    for lam_k in study.range_lambdas():
        row: dict[str, Any] = {"model": model, "lam": lam_k, **top_keywords(study), "eps": study.top.eps_for(model)}
        remark = []
        th = results[_threshold_unit(study, model, lam_k)]
        if "failed" in th:
            remark.append(th["failed"])
            failed.append(f"{lam_k:g}")
            th = {}
        for state in ("upright", "inverted"):
            v = th.get(state)
            if v is not None and not finite(v):
                remark.append(f"{state}: no change of stability in the scanned spin range")
                v = None
            row[state] = finite_or_none(v)
            row[f"L_{state}"] = _jellett_of_vertical(state, lam_k, alpha, v)
            if physical is not None:  # the same threshold as a spin of the real top
                row[f"{state}_rad_s"] = None if row[state] is None else physical.spin_rad_s(row[state])
                row[f"{state}_rpm"] = None if row[state] is None else physical.spin_rpm(row[state])
        row["note"] = "; ".join(remark)
        thr_rows.append(row)
    n_bad = sum(1 for r in thr_rows if "scanned spin range" in r["note"])
    if n_bad:
        notes.append(f"vertical thresholds: {n_bad} lambda(s) without a change of stability in the scanned spins")
    if failed:
        notes.append(
            f"vertical thresholds failed at lam = {', '.join(failed)} (empty cells; see the note column "
            "of vertical_thresholds.csv)"
        )

    loci: list[dict[str, Any]] = []
    points: list[dict[str, Any]] = []
    if has_pivot_torque(model):
        notes.append(
            f"{model} friction has no rolling equilibria and no Jellett integral: the chart shows the "
            "vertical thresholds only (as the Jellett value of the vertical state at the threshold spin)"
        )
    else:
        chart = results[_loci_unit(study, model)]
        loci, points = chart["loci"], chart["points"]
    chart_rows, dropped = locus_rows(loci, model, {**top_keywords(study), "amplitude": study.numerics.amplitude})
    point_rows = []
    for p in points:
        if not all(finite(p[a]) for a in ("lam", "L", "W", "theta")):
            dropped += 1
            continue
        point_rows.append(
            {
                "model": model,
                "label": p["label"],
                **top_keywords(study),
                "lam": float(p["lam"]),
                "L": float(p["L"]),
                "W": float(p["W"]),
                "theta": float(p["theta"]),
                "note": p["note"],
            }
        )
    if dropped:
        notes.append(f"{dropped} non-finite locus point(s) dropped")

    # how the nutation boundaries move with lam: the curves at a few lam across the range
    family = [(lm, boundaries_of(study, model, lm, results)) for lm in _family_lams(study)]
    family_rows = []
    for lm, branches in family:
        for b_id, br in enumerate(branches):
            for j, (W, th) in enumerate(zip(br.W, br.theta)):
                if finite(W) and finite(th):
                    family_rows.append(
                        {
                            "model": model,
                            "lam": lm,
                            **top_keywords(study),
                            "amplitude": study.numerics.amplitude,
                            "branch": b_id,
                            "point": j,
                            "W": float(W),
                            "theta": float(th),
                        }
                    )

    name = f"stability_chart/{model}"
    products = {
        f"{name}.json": {
            "model": model,
            "model_title": model_title(model),
            "conserves_jellett": not has_pivot_torque(model),
            "lam_range": [lr.min, lr.max],
            "top": top_keywords(study),
            "loci": [{"label": lc["label"], "lam": lc["lam"], "L": lc["L"]} for lc in loci],
            "points": [{"label": r["label"], "lam": r["lam"], "L": r["L"]} for r in point_rows],
            "thresholds": [
                {"lam": r["lam"], "L_upright": r["L_upright"], "L_inverted": r["L_inverted"], "note": r["note"]}
                for r in thr_rows
            ],
        },
        f"{name}_family.json": {
            "model": model,
            "model_title": model_title(model),
            "window": list(study.window.as_tuple()),
            "top": top_keywords(study),
            "family": [
                {"lam": lm, "boundaries": results[boundaries_unit(study, model, lm)]} for lm in _family_lams(study)
            ],
        },
    }
    tables = {"vertical_thresholds": thr_rows, "nutation_family": family_rows}
    if not has_pivot_torque(model):
        tables.update({"stability_chart": chart_rows, "stability_chart_points": point_rows})
    figures = {
        f"stability_chart_{model}": FigureSpec("stability_chart:render_chart", {"product": name}),
        f"nutation_boundaries_vs_lam_{model}": FigureSpec(
            "stability_chart:render_boundary_family", {"product": f"{name}_family"}
        ),
    }
    return TaskOutput(tables, figures, notes, products)


STABILITY_CHART = Product(
    "stability_chart",
    "model",
    task_stability_chart,
    units_stability_chart,
    renderers=("stability_chart",),
    default=with_range,
    needs=needs_range("stability_chart"),
)
