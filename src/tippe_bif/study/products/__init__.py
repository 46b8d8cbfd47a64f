"""The data products of a study: one module per product kind, the registry `TASKS`, and how to add a product.

Module (same name in `tippe_bif.plots`)  compute items
--------------------------------------  ------------------------------------------------
``portraits``                           phase_portraits, equilibria, nutation_boundaries
``comparison``                          comparison
``lambda_continuation``                 lambda_continuation
``stability_chart``                     stability_chart
``validation``                          validation
``boundary_topology``                   boundary_topology
``friction_models``                     friction_models
``outcome_map``                         outcome_map
``parameter_chart``                     parameter_chart

Each module's docstring lists its tables, stored products and figures; docs/study-format.md lists every column.

How a product flows
-------------------
1. **Work units** (``units_<item>(study, model, lam) -> [Unit]``): the expensive, independent pieces, each a pure
   module-level function of JSON-like inputs returning picklable data (numbers, arrays, lists, dicts; *not*
   CasADi objects or live solver state).  The runner collects the units of every planned call, de-duplicates
   them by key (inputs + code version: a curve shared by three tasks is traced once) and runs them through
   `tippe_bif.execution` (serial, local processes or a Dask cluster; each finished unit cached on disk).
2. **Task** (``task_<item>(study, model, lam) -> TaskOutput``), in the main process, in a fixed order: reads its
   units' results with `tippe_bif.study.units.result(unit)` (same Unit -> same key), and returns
   ``tables`` (tidy rows -> ``<table>.csv``), ``products`` (``"<kind>/<name>.json"`` -> JSON-like data,
   ``"<kind>/<name>.npz"`` -> {name: array}; written under ``products/``), ``figures`` (stem -> `FigureSpec`)
   and ``notes``.  The task never draws.
3. **Renderer** (``tippe_bif.plots.<kind>.render_<figure>(products: ProductFolder, **args) -> Figure``): reads
   the stored products (``products.json(name)``, ``products.arrays(name)``) and draws; it imports neither the
   model nor the analysis.  ``FigureSpec("<kind>:render_<figure>", {JSON args})`` names it; the runner writes
   the list of figures to ``products/figures.json`` and renders them from the files on disk, exactly as
   ``tippe-bif render`` does later.

Adding a product ``foo``
------------------------
* ``src/tippe_bif/study/products/foo.py``: work-unit function(s), ``units_foo``, ``task_foo`` (as above);
* ``src/tippe_bif/plots/foo.py``: the figure function(s) and ``render_*``; add ``"foo"`` to
  `tippe_bif.plots.RENDER_MODULES`;
* the registry entry below: ``"foo": TaskSpec(task_foo, scope, requires=(physics names), units=units_foo)``;
* the compute item in `tippe_bif.study.schema.COMPUTE_ITEMS` (and its keys), its tables and products in
  docs/study-format.md, a test (tests/test_products.py shows a complete example with a test double).
Scopes: ``model_lambda`` (called per model and λ), ``model`` (per model; lam None), ``lambda`` (per λ; model
None), ``study`` (once, after the others; both None).
"""

from __future__ import annotations

from tippe_bif.study.contract import TaskSpec
from tippe_bif.study.products._common import curve_rows
from tippe_bif.study.products.boundary_topology import task_boundary_topology, units_boundary_topology
from tippe_bif.study.products.comparison import task_comparison, units_comparison
from tippe_bif.study.products.friction_models import task_friction_models, units_friction_models
from tippe_bif.study.products.lambda_continuation import task_lambda_continuation, units_lambda_continuation
from tippe_bif.study.products.outcome_map import task_outcome_map, units_outcome_map
from tippe_bif.study.products.parameter_chart import task_parameter_chart, units_parameter_chart
from tippe_bif.study.products.portraits import (
    boundaries_of,
    equilibria_of,
    organising_of,
    task_equilibria,
    task_nutation_boundaries,
    task_phase_portraits,
    units_equilibria,
    units_nutation_boundaries,
    units_phase_portraits,
)
from tippe_bif.study.products.stability_chart import task_stability_chart, units_stability_chart
from tippe_bif.study.products.validation import VALIDATION, task_validation, units_validation

TASKS: dict[str, TaskSpec] = {
    "phase_portraits": TaskSpec(
        task_phase_portraits,
        "model_lambda",
        ("equilibrium_branches", "nutation_boundaries", "organising_curves", "averaged_rates"),
        units_phase_portraits,
    ),
    "equilibria": TaskSpec(task_equilibria, "model_lambda", ("equilibrium_branches",), units_equilibria),
    "nutation_boundaries": TaskSpec(
        task_nutation_boundaries, "model_lambda", ("nutation_boundaries",), units_nutation_boundaries
    ),
    "lambda_continuation": TaskSpec(
        task_lambda_continuation, "model", ("lambda_continuation",), units_lambda_continuation
    ),
    "stability_chart": TaskSpec(
        task_stability_chart,
        "model",
        ("stability_chart", "vertical_thresholds", "nutation_boundaries"),
        units_stability_chart,
    ),
    "comparison": TaskSpec(
        task_comparison,
        "study",
        ("averaged_rates", "equilibrium_branches", "nutation_boundaries", "organising_curves"),
        units_comparison,
    ),
    "friction_models": TaskSpec(
        task_friction_models,
        "study",
        ("tippe_bif.analysis.friction_comparison:drift_comparison", "nutation_boundaries", "contact_resultants"),
        units_friction_models,
    ),
    "validation": TaskSpec(
        task_validation,
        "model_lambda",
        (VALIDATION, "equilibrium_branches", "nutation_boundaries", "organising_curves", "averaged_rates"),
        units_validation,
    ),
    "boundary_topology": TaskSpec(
        task_boundary_topology, "model", ("boundary_topology", "nutation_boundaries"), units_boundary_topology
    ),
    "outcome_map": TaskSpec(task_outcome_map, "model", ("outcome",), units_outcome_map, staged=True),
    "parameter_chart": TaskSpec(
        task_parameter_chart,
        "model",
        ("classify", "locus", "tippe_bif.analysis.parameter_space:group_boundaries"),
        units_parameter_chart,
    ),
}

__all__ = ["TASKS", "boundaries_of", "curve_rows", "equilibria_of", "organising_of"]
