"""Full simulations against the averaged prediction (compute item ``validation``, scope model, λ).

Table ``validation`` (rows of `tippe_bif.analysis.validation.validate_averaging`: the first-order averaged run's
errors and, in the ``*_o2`` columns, those of the run with the O(c^2) drift); figures
``validation_<model>_lam<λ>`` (the motions over the phase portrait) and ``..._start<k>`` (Θ, c, E, L against
time), drawn from ``products/validation/<model>_lam<λ>.json|.npz`` and the portrait product of (model, λ)
(formats: `tippe_bif.plots.validation`, `tippe_bif.plots.portraits`).  Work units: the validation of (model, λ)
and the portrait's units.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tippe_bif.analysis.validation import validate_averaging
from tippe_bif.execution import Unit
from tippe_bif.stored import VALIDATION_SERIES_KEYS as SERIES_KEYS
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput, needs_lambdas
from tippe_bif.study.products._common import model_title, slug_number, time_unit_s, top_keywords
from tippe_bif.study.products.portraits import portrait_product, portrait_units
from tippe_bif.study.spec import StudySpec as Study


def validation_run(model: str, **wanted: Any) -> dict[str, Any]:
    """WORK UNIT: `validate_averaging(model, ...)`: its rows (table ``validation``) and its series, as arrays."""
    out = validate_averaging(model, **wanted)
    series = [{k: np.asarray(s[k], dtype=float) for k in SERIES_KEYS} for s in out.series]
    return {"tables": {"validation": [dict(r) for r in out.rows]}, "series": series}


def _unit(study: Study, model: str, lam: float) -> Unit:
    study.top_parameters(lam, model)
    wanted: dict[str, Any] = {
        "lam": lam,
        **top_keywords(study),
        "eps": study.top.eps_for(model),
        "amplitude": study.numerics.amplitude,
    }
    if study.validation is not None and study.validation.starts is not None:
        wanted["starts"] = [[s.W, s.theta, s.c] for s in study.validation.starts]
    if study.validation is not None and study.validation.t_max is not None:
        wanted["t_max"] = study.validation.t_max
    return Unit(validation_run, {"model": model, **wanted}, label=f"validation ({model}, lam={lam:g})")


def units_validation(study: Study, model: str, lam: float) -> list[Unit]:
    return [_unit(study, model, lam), *portrait_units(study, model, lam)]


def task_validation(study: Study, model: str, lam: float, results: Results) -> TaskOutput:
    """Full simulations against the averaged prediction, by tippe_bif.analysis.validation.validate_averaging."""
    out = results[_unit(study, model, lam)]
    series = out["series"]
    figures: dict[str, FigureSpec] = {}
    products: dict[str, Any] = {}
    if series:
        portrait = portrait_product(study, model, lam, results)
        name = f"validation/{model}_lam{slug_number(lam)}"
        products.update(portrait.files)
        products[f"{name}.json"] = {
            "model": model,
            "model_title": model_title(model),
            "lam": lam,
            "eps": study.top.eps_for(model),
            "time_unit_s": time_unit_s(study),
            "starts": len(series),
            # why each run ended, for the figure (the same words as stop_full / stop_avg in validation.csv)
            "stops": [
                {"full": str(row.get("stop_full", "")), "averaged": str(row.get("stop_avg", ""))}
                for row in out["tables"].get("validation", [])
            ],
            "portrait": portrait.name,
        }
        products[f"{name}.npz"] = {f"s{k}_{key}": s[key] for k, s in enumerate(series, start=1) for key in SERIES_KEYS}
        figures[f"validation_{model}_lam{lam:g}"] = FigureSpec("validation:render_overlay", {"product": name})
        for k in range(1, len(series) + 1):
            figures[f"validation_{model}_lam{lam:g}_start{k}"] = FigureSpec(
                "validation:render_time_series", {"product": name, "start": k}
            )
    T = time_unit_s(study)
    if T is not None:  # a physical top: the run's length in seconds too
        for rows in out["tables"].values():
            for row in rows:
                if row.get("t_end") is not None:
                    row["t_end_s"] = float(row["t_end"]) * T
    return TaskOutput(out["tables"], figures, [], products)


VALIDATION = Product(
    "validation",
    "model_lambda",
    task_validation,
    units_validation,
    renderers=("validation", "portraits"),
    needs=needs_lambdas("validation"),
)
