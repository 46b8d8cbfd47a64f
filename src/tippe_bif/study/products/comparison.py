"""The friction laws compared at every λ of the study (compute item ``comparison``, scope study).

Table ``comparison``: per model and λ, the share of the window where the nutation grows, the number of
equilibrium points (stable ones) and special points.  Figures ``comparison_grid`` (every portrait in a grid) and
``comparison_lam<λ>`` (the laws' curves overlaid), drawn from the portrait products of
`tippe_bif.study.products.portraits`, whose work units this task shares.
"""

from __future__ import annotations

import numpy as np

from tippe_bif.execution import Unit
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput, needs_lambdas
from tippe_bif.study.products._common import slug_number, top_keywords
from tippe_bif.study.products.portraits import (
    boundaries_of,
    equilibria_of,
    field_of,
    portrait_product,
    portrait_units,
)
from tippe_bif.study.spec import StudySpec as Study


def units_comparison(study: Study, model: None = None, lam: None = None) -> list[Unit]:
    return [u for lam_k in study.lambdas or [] for m in study.models for u in portrait_units(study, m, lam_k)]


def task_comparison(study: Study, model: None, lam: None, results: Results) -> TaskOutput:
    """All models at every λ: the comparison grid, an overlay per λ, and where the nutation grows."""
    lams, models = list(study.lambdas or []), list(study.models)
    rows, notes, products = [], [], {}
    cells: dict[str, str] = {}
    for lam_k in lams:
        for m in models:
            c = np.asarray(field_of(study, m, lam_k, results)["c"])
            defined = np.isfinite(c)
            eq = equilibria_of(study, m, lam_k, results)
            n_eq = sum(len(b) for b in eq)
            n_st = sum(int(np.sum(b.stable)) for b in eq)
            rows.append(
                {
                    "model": m,
                    "lam": lam_k,
                    **top_keywords(study),
                    "eps": study.top.eps_for(m),
                    "amplitude": study.numerics.amplitude,
                    "grid_points": int(c.size),
                    "undefined_fraction": float(1 - defined.mean()),
                    "growth_fraction": float((c[defined] > 0).mean()) if defined.any() else None,
                    "equilibrium_branches": len(eq),
                    "equilibrium_points": n_eq,
                    "stable_equilibrium_points": n_st,
                    "special_points": " ".join(
                        sorted(sp.label for b in eq for sp in b.special_points if sp.label != "EP")
                    ),
                    "nutation_boundaries": len(boundaries_of(study, m, lam_k, results)),
                }
            )
            if not defined.any():
                notes.append(f"{m}, lam={lam_k:g}: the nutation rate is undefined on the whole grid")
            product = portrait_product(study, m, lam_k, results)
            products.update(product.files)
            cells[f"{m} {lam_k!r}"] = product.name
    figures = {
        "comparison_grid": FigureSpec("comparison:render_grid", {"models": models, "lams": lams, "cells": cells})
    }
    for lam_k in lams:
        portraits = {m: cells[f"{m} {lam_k!r}"] for m in models}
        figures[f"comparison_lam{slug_number(lam_k)}"] = FigureSpec(
            "comparison:render_overlay", {"lam": lam_k, "portraits": portraits}
        )
    return TaskOutput({"comparison": rows}, figures, notes, products)


def _default(study: Study) -> bool:
    return study.lambdas is not None and len(study.models) >= 2


def _needs(study: Study) -> tuple[str, str] | None:
    lacking = needs_lambdas("comparison")(study)
    if lacking is None and len(study.models) < 2:
        return "compute.comparison", f"needs at least 2 models; got {study.models!r}"
    return lacking


COMPARISON = Product(
    "comparison",
    "study",
    task_comparison,
    units_comparison,
    renderers=("comparison", "portraits"),
    default=_default,
    needs=_needs,
)
