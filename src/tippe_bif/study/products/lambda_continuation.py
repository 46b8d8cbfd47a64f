"""The rolling family at each Jellett constant L continued in λ (compute item ``lambda_continuation``, scope model).

Tables ``lambda_continuation``, ``..._special_points``, ``..._branches``; a figure ``bifurcation_<model>_L<L>`` per
L, drawn from the product ``products/lambda_continuation/<model>_L<L>.json`` (format:
`tippe_bif.plots.lambda_continuation`).  One work unit per (model, L).
"""

from __future__ import annotations

from typing import Any

from tippe_bif.curve import curves_from_docs
from tippe_bif.curve_tables import curve_rows
from tippe_bif.execution import Unit
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput, with_range
from tippe_bif.study.products._common import (
    base_columns,
    has_pivot_torque,
    model_title,
    slug_number,
    top_keywords,
    with_continuation,
)
from tippe_bif.study.products.curve_units import lambda_curves
from tippe_bif.study.spec import StudySpec as Study

TABLES = ("lambda_continuation", "lambda_continuation_special_points", "lambda_continuation_branches")


def _unit(study: Study, model: str, L: float) -> Unit:
    lr = study.lambda_range
    assert lr is not None  # the schema requires lambda_range for this item
    kwargs: dict[str, Any] = {
        "model": model,
        "L": L,
        "lam_range": [lr.min, lr.max],
        **top_keywords(study),
        "amplitude": study.numerics.amplitude,
    }
    return Unit(lambda_curves, with_continuation(kwargs, study), label=f"lambda_continuation ({model}, L={L:g})")


def _jellett_values(study: Study) -> list[float]:
    return list(study.lambda_continuation.jellett_L) if study.lambda_continuation is not None else []


def units_lambda_continuation(study: Study, model: str, lam: None = None) -> list[Unit]:
    if has_pivot_torque(model):
        return []
    return [_unit(study, model, L) for L in _jellett_values(study)]


def task_lambda_continuation(study: Study, model: str, lam: None, results: Results) -> TaskOutput:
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
        docs = results[_unit(study, model, L)]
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


def _needs(study: Study) -> tuple[str, str] | None:
    if study.lambda_range is None:
        return "compute.lambda_continuation", "needs 'lambda_range' {min, max}"
    if study.lambda_continuation is None:
        return "compute.lambda_continuation", "needs 'lambda_continuation.jellett_L' (a list of L)"
    return None


LAMBDA_CONTINUATION = Product(
    "lambda_continuation",
    "model",
    task_lambda_continuation,
    units_lambda_continuation,
    renderers=("lambda_continuation",),
    default=lambda study: with_range(study) and study.lambda_continuation is not None,
    needs=_needs,
)
