"""The data products of a study: one module per product kind, the product list `PRODUCTS`, and how to add one.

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
``curve_units`` holds the work units that trace curves (shared by several products) and ``_common`` the helpers
(the top's keywords, the curve units' common inputs; the tidy rows of curves and loci are `tippe_bif.curve_tables`).

How a product flows
-------------------
Each product is one `tippe_bif.study.contract.Product`, declared at the end of its module (``PHASE_PORTRAITS =
Product("phase_portraits", "model_lambda", task_phase_portraits, units_phase_portraits, renderers=("portraits",),
default=..., needs=...)``) and listed once in `PRODUCTS` below.  The schema's compute section
(`tippe_bif.study.schema.COMPUTE_ITEMS`, `Compute`, the defaults and needs of each item) and the renderer list
(`RENDER_MODULES`) are made from that list.

1. **Work units** (``units(study, model, lam) -> [Unit]``): the expensive, independent pieces, each a pure
   module-level function of JSON-like inputs returning picklable data (numbers, arrays, lists, dicts; *not*
   CasADi objects or live solver state), calling the physics it needs directly (imported from
   `tippe_bif.analysis` / `tippe_bif.model`).  The runner collects the units of every planned call, de-duplicates
   them by key (function, inputs, code version: a curve shared by three products is traced once) and runs them
   through `tippe_bif.execution` (serial, local processes or a Dask cluster; each finished unit cached on disk).
   A *staged* product (an adaptive map) takes the results so far as a fourth argument and is asked again after
   each batch, until it declares no new unit.
2. **Assembly** (``assemble(study, model, lam, results) -> TaskOutput``), in the main process, in a fixed order:
   reads its units' results as ``results[unit]`` (the same Unit gives the same key; a unit it did not declare
   raises `MissingResult`, naming the unit) and returns ``tables`` (tidy rows -> ``<table>.csv``), ``products``
   (``"<kind>/<name>.json"`` -> JSON-like data, ``"<kind>/<name>.npz"`` -> {name: array}; written under
   ``products/``), ``figures`` (stem -> `FigureSpec`) and ``notes``.  It never draws.
3. **Renderer** (``tippe_bif.plots.<kind>.render_<figure>(products: ProductFolder, **args) -> Figure``): reads
   the stored products (``products.json(name)``, ``products.arrays(name)``) and draws; it imports neither the
   model nor the analysis.  ``FigureSpec("<kind>:render_<figure>", {JSON args})`` names it; the runner writes
   the list of figures to ``products/figures.json`` and renders them from the files on disk, exactly as
   ``tippe-bif render`` does later.

`tippe_bif.study.compute_product(product, study, model, lam)` runs one product's units in this process and
assembles it (tests, notebooks).

Adding a product ``foo``
------------------------
* ``src/tippe_bif/study/products/foo.py``: its work-unit function(s), ``units_foo``, ``task_foo`` (as above) and
  ``FOO = Product("foo", scope, task_foo, units_foo, renderers=("foo",), default=..., needs=...)``;
* ``src/tippe_bif/plots/foo.py``: the figure function(s) and ``render_*``;
* one line: ``foo.FOO`` in `PRODUCTS` below (its place there is its column in the compute section and its place
  in the run);
* its tables and products in docs/study-format.md, its study keys (if it reads a section of its own: a model in
  `tippe_bif.study.sections`, a field of `tippe_bif.study.spec.StudySpec`), a test (tests/test_products.py shows a
  complete example with a test double).
Scopes: ``model_lambda`` (called per model and λ), ``model`` (per model; lam None), ``lambda`` (per λ; model
None), ``study`` (once, after the others; both None).
"""

from __future__ import annotations

from tippe_bif.study.contract import Product
from tippe_bif.study.products import (
    boundary_topology,
    comparison,
    friction_models,
    lambda_continuation,
    outcome_map,
    parameter_chart,
    portraits,
    stability_chart,
    validation,
)

# the products, in the order of the compute section and of a run's calls
PRODUCTS: tuple[Product, ...] = (
    portraits.PHASE_PORTRAITS,
    portraits.EQUILIBRIA,
    portraits.NUTATION_BOUNDARIES,
    lambda_continuation.LAMBDA_CONTINUATION,
    stability_chart.STABILITY_CHART,
    comparison.COMPARISON,
    validation.VALIDATION,
    boundary_topology.BOUNDARY_TOPOLOGY,
    friction_models.FRICTION_MODELS,
    outcome_map.OUTCOME_MAP,
    parameter_chart.PARAMETER_CHART,
)
# by compute item (what `tippe_bif.study.run_study` looks its products up in)
TASKS: dict[str, Product] = {p.name: p for p in PRODUCTS}
# the tippe_bif.plots modules that draw the products' figures
RENDER_MODULES: tuple[str, ...] = tuple(dict.fromkeys(m for p in PRODUCTS for m in p.renderers))

__all__ = ["PRODUCTS", "RENDER_MODULES", "TASKS"]
