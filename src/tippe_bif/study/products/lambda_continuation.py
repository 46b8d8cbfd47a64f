"""The rolling family at each Jellett constant L continued in λ (compute item ``lambda_continuation``, scope model).

Tables ``lambda_continuation``, ``..._special_points``, ``..._branches``; a figure ``bifurcation_<model>_L<L>`` per
L, drawn from the product ``products/lambda_continuation/<model>_L<L>.json`` (format:
`tippe_bif.plots.lambda_continuation`).  One work unit per (model, L).
"""

from __future__ import annotations

from typing import Any

from tippe_bif.curve import curves_from_docs
from tippe_bif.execution import Unit
from tippe_bif.study.contract import FigureSpec, TaskOutput
from tippe_bif.study.products._common import (
    base_columns,
    curve_rows,
    has_pivot_torque,
    model_title,
    slug_number,
    top_keywords,
    traced_curves,
    with_continuation,
)
from tippe_bif.study.schema import Study
from tippe_bif.study.units import result

TABLES = ("lambda_continuation", "lambda_continuation_special_points", "lambda_continuation_branches")


def _unit(study: Study, model: str, L: float) -> Unit:
    lr = study.lambda_range
    assert lr is not None  # the schema requires lambda_range for this item
    kwargs: dict[str, Any] = {
        "function": "lambda_continuation",
        "model": model,
        "L": L,
        "lam_range": [lr.min, lr.max],
        **top_keywords(study),
        "amplitude": study.numerics.amplitude,
    }
    return Unit(traced_curves, with_continuation(kwargs, study), label=f"lambda_continuation ({model}, L={L:g})")


def _jellett_values(study: Study) -> list[float]:
    return list(study.lambda_continuation.jellett_L) if study.lambda_continuation is not None else []


def units_lambda_continuation(study: Study, model: str, lam: None = None) -> list[Unit]:
    if has_pivot_torque(model):
        return []
    return [_unit(study, model, L) for L in _jellett_values(study)]


def task_lambda_continuation(study: Study, model: str, lam: None = None) -> TaskOutput:
    """The rolling family at each Jellett constant L, continued in λ over lambda_range; a diagram per L."""
    lr = study.lambda_range
    assert lr is not None
    tables: dict[str, list] = {name: [] for name in TABLES}
    if has_pivot_torque(model):
        return TaskOutput(
            tables,
            {},
            [f"{model} friction has no rolling equilibria and no Jellett integral: no lambda-continuation at fixed L"],
        )
    figures, notes, products = {}, [], {}
    for L in _jellett_values(study):
        docs = result(_unit(study, model, L))
        branches = curves_from_docs(docs)
        rows = curve_rows(branches, base_columns(study, model, None, L=L), coords=("lam", "W", "theta"))
        for name, part in zip(TABLES, rows[:3]):
            tables[name] += part
        notes += [f"L={L:g}: {n}" for n in rows[3]]
        if not branches:
            notes.append(
                f"L={L:g}: no rolling precession with this Jellett constant for lam in [{lr.min:g}, {lr.max:g}]"
            )
        name = f"lambda_continuation/{model}_L{slug_number(L)}"
        products[f"{name}.json"] = {
            "model": model,
            "model_title": model_title(model),
            "L": L,
            "lam_range": [lr.min, lr.max],
            "top": top_keywords(study),
            "amplitude": study.numerics.amplitude,
            "branches": docs,
        }
        figures[f"bifurcation_{model}_L{slug_number(L)}"] = FigureSpec(
            "lambda_continuation:render_bifurcation", {"product": name}
        )
    return TaskOutput(tables, figures, notes, products)
