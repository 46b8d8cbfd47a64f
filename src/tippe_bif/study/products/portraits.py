"""Phase portraits at each (model, λ): equilibria or organising curves, nutation boundaries, the averaged field.

compute items (scope model, λ)
    phase_portraits       tables phase_portraits, phase_portraits_special_points, phase_portraits_branches;
                          figure phase_portrait_<model>_lam<λ>
    equilibria            tables equilibria, equilibria_special_points, equilibria_branches; no figure
    nutation_boundaries   tables nutation_boundaries, ..._special_points, ..._branches; no figure

Data product ``products/portraits/<model>_lam<λ>.json|.npz`` (format: `tippe_bif.plots.portraits`), written by
every task that draws a portrait (phase_portraits, comparison, validation).  Work units per (model, λ): the
equilibrium branches (laws without pivot torque), the organising curves (laws with it: no-slip curve,
nullclines), the nutation boundaries, and the averaged field on the study's grid; each is computed once per run
and shared by the tasks above.

Every point row is tidy and self-describing (model, lam, the top, the amplitude measure, the kind of curve,
branch and point index, W, theta, stable, label).  `stable` means, per kind of curve: equilibria -- the
equilibrium is stable (transverse index and nutation); nutation boundary -- the slow flow there carries the
state into the region where the nutation decays; no-slip curve -- the flow crosses it towards decreasing slip;
nullclines -- empty (no meaning).  `label` is the AUTO label (EP, LP, BP, HB, UZ) of a special point, which the
continuation inserts into its branch, and empty elsewhere.  Non-finite points are dropped and counted in a note.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tippe_bif.curve import Curve, curves_from_docs
from tippe_bif.curve_tables import curve_rows
from tippe_bif.execution import Unit
from tippe_bif.model.averaged import averaged_rates
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput, needs_lambdas, with_lambdas
from tippe_bif.study.products._common import (
    base_columns,
    curve_tables,
    curve_unit,
    has_pivot_torque,
    model_title,
    plane_inputs,
    slug_number,
    top_keywords,
)
from tippe_bif.study.products.curve_units import boundary_curves, equilibrium_curves, organising_curve_docs
from tippe_bif.study.spec import StudySpec as Study

FIELD_DTYPE = np.float32  # drawing precision; the CSVs and the API carry the full numbers


def averaged_field(
    model: str, *, lam: float, alpha: float, mu: float, rho: float, window: list, grid: list, amplitude: str
) -> dict[str, np.ndarray]:
    """WORK UNIT: the averaged slow field on the (W, Θ) grid: W, theta (1-D), c, L, U, dW, dtheta (nΘ, nW)."""
    W = np.linspace(window[0], window[1], int(grid[0]))
    T = np.linspace(window[2], window[3], int(grid[1]))
    WW, TT = np.meshgrid(W, T)
    rates = averaged_rates(model, WW, TT, lam=lam, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
    return {
        "W": W,
        "theta": T,
        "c": np.asarray(rates["c"], float),
        "L": np.asarray(rates["L"], float),
        "U": np.asarray(rates["U"], float),
        "dW": np.asarray(rates["W"], float),
        "dtheta": np.asarray(rates["theta"], float),
    }


def field_unit(study: Study, model: str, lam: float) -> Unit:
    return Unit(averaged_field, plane_inputs(study, model, lam), label=f"averaged field ({model}, lam={lam:g})")


def equilibria_unit(study: Study, model: str, lam: float) -> Unit | None:
    return (
        None if has_pivot_torque(model) else curve_unit(equilibrium_curves, "equilibrium_branches", study, model, lam)
    )


def boundaries_unit(study: Study, model: str, lam: float) -> Unit:
    return curve_unit(boundary_curves, "nutation_boundaries", study, model, lam)


def organising_unit(study: Study, model: str, lam: float) -> Unit | None:
    """No-slip curve and nullclines: only for laws without equilibria (Contensou)."""
    if not has_pivot_torque(model):
        return None
    return curve_unit(organising_curve_docs, "organising_curves", study, model, lam, amplitude=False)


def portrait_units(study: Study, model: str, lam: float) -> list[Unit]:
    units = [equilibria_unit(study, model, lam), organising_unit(study, model, lam), boundaries_unit(study, model, lam)]
    return [u for u in units if u is not None] + [field_unit(study, model, lam)]


def _curves(unit: Unit | None, results: Results) -> list[dict[str, Any]]:
    return [] if unit is None else results[unit]


def equilibria_of(study: Study, model: str, lam: float, results: Results) -> list[Curve]:
    """Equilibrium branches of (model, λ), computed once per run ([] for laws with pivot torque)."""
    return curves_from_docs(_curves(equilibria_unit(study, model, lam), results))


def boundaries_of(study: Study, model: str, lam: float, results: Results) -> list[Curve]:
    return curves_from_docs(_curves(boundaries_unit(study, model, lam), results))


def organising_of(study: Study, model: str, lam: float, results: Results) -> list[Curve]:
    return curves_from_docs(_curves(organising_unit(study, model, lam), results))


def field_of(study: Study, model: str, lam: float, results: Results) -> dict[str, np.ndarray]:
    return results[field_unit(study, model, lam)]


@dataclass(frozen=True)
class PortraitProduct:
    name: str  # under products/, without suffix
    files: dict[str, Any]


def portrait_product(study: Study, model: str, lam: float, results: Results) -> PortraitProduct:
    """The stored portrait of (model, λ): curves and parameters (JSON) and the field grid (npz)."""
    name = f"portraits/{model}_lam{slug_number(lam)}"
    meta = {
        "model": model,
        "model_title": model_title(model),
        "lam": lam,
        "top": top_keywords(study),
        "eps": study.top.eps_for(model),
        "window": list(study.window.as_tuple()),
        "grid": list(study.numerics.grid),
        "amplitude": study.numerics.amplitude,
        "conserves_jellett": not has_pivot_torque(model),
        "equilibria": _curves(equilibria_unit(study, model, lam), results),
        "boundaries": _curves(boundaries_unit(study, model, lam), results),
        "curves": _curves(organising_unit(study, model, lam), results),
    }
    grid = field_of(study, model, lam, results)
    arrays = {k: (v if k in ("W", "theta") else np.asarray(v, FIELD_DTYPE)) for k, v in grid.items()}
    return PortraitProduct(name, {f"{name}.json": meta, f"{name}.npz": arrays})


# ------------------------------------------------------------------------------------------ tasks
def task_phase_portraits(study: Study, model: str, lam: float, results: Results) -> TaskOutput:
    """Equilibria or organising curves, nutation boundaries and special points at one (model, λ); a figure."""
    eq = equilibria_of(study, model, lam, results)
    nb = boundaries_of(study, model, lam, results)
    oc = organising_of(study, model, lam, results)
    counters: dict = {}
    base = base_columns(study, model, lam)
    parts = [curve_rows(branches, base, counters=counters) for branches in (eq, oc, nb)]
    rows: tuple[list, ...] = tuple(sum((list(p[i]) for p in parts), []) for i in range(4))
    notes = rows[3]
    if has_pivot_torque(model):
        notes = notes + [
            f"{model} friction has no equilibria in the (W, theta) plane: its no-slip curve and "
            "nullclines are drawn instead"
        ]
    product = portrait_product(study, model, lam, results)
    figure = FigureSpec("portraits:render_portrait", {"portrait": product.name})
    return TaskOutput(
        curve_tables("phase_portraits", rows),
        {f"phase_portrait_{model}_lam{slug_number(lam)}": figure},
        notes,
        product.files,
    )


def task_equilibria(study: Study, model: str, lam: float, results: Results) -> TaskOutput:
    """The equilibrium branches at one (model, λ), no figure."""
    rows = curve_rows(equilibria_of(study, model, lam, results), base_columns(study, model, lam))
    notes = list(rows[3])
    if has_pivot_torque(model):
        notes.append(f"{model} friction has no equilibria in the (W, theta) plane (no rows)")
    return TaskOutput(curve_tables("equilibria", rows), {}, notes)


def task_nutation_boundaries(study: Study, model: str, lam: float, results: Results) -> TaskOutput:
    """The nutation boundaries at one (model, λ), no figure."""
    rows = curve_rows(boundaries_of(study, model, lam, results), base_columns(study, model, lam))
    return TaskOutput(curve_tables("nutation_boundaries", rows), {}, list(rows[3]))


def units_phase_portraits(study: Study, model: str, lam: float) -> list[Unit]:
    return portrait_units(study, model, lam)


def units_equilibria(study: Study, model: str, lam: float) -> list[Unit]:
    unit = equilibria_unit(study, model, lam)
    return [] if unit is None else [unit]


def units_nutation_boundaries(study: Study, model: str, lam: float) -> list[Unit]:
    return [boundaries_unit(study, model, lam)]


PHASE_PORTRAITS = Product(
    "phase_portraits",
    "model_lambda",
    task_phase_portraits,
    units_phase_portraits,
    renderers=("portraits",),
    default=with_lambdas,
    needs=needs_lambdas("phase_portraits"),
)
EQUILIBRIA = Product(
    "equilibria",
    "model_lambda",
    task_equilibria,
    units_equilibria,
    default=with_lambdas,
    needs=needs_lambdas("equilibria"),
)
NUTATION_BOUNDARIES = Product(
    "nutation_boundaries",
    "model_lambda",
    task_nutation_boundaries,
    units_nutation_boundaries,
    default=with_lambdas,
    needs=needs_lambdas("nutation_boundaries"),
)
