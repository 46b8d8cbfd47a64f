"""Publication figures of the tippe top's slow dynamics, drawn from stored data products only.

One module per product kind, with the same name as the task module that computes the product
(`tippe_bif.study.products.<kind>`): ``portraits`` (phase portraits), ``comparison`` (the laws side by side),
``lambda_continuation`` (bifurcation diagrams), ``stability_chart`` ((λ, L) charts, boundary families),
``validation`` (full against averaged motions), ``boundary_topology`` (topology changes of the nutation boundaries
in λ), ``outcome_map`` (where the full top ends over a parameter plane).  Each module has

* figure functions taking plain data (numpy arrays and duck-typed branch objects: only the attributes named
  in their docstrings are read), drawing on a `matplotlib.figure.Figure` made without pyplot (no global state,
  no backend needed) and returning it; and
* renderers ``render_*(products: ProductFolder, **args) -> Figure`` that read a stored product of the run
  folder and call a figure function.  The study's figure list (``products/figures.json``) names them as
  ``"<module>:<function>"`` with their JSON arguments; `renderer` resolves such a name (the list of this
  package's renderer modules is made by the study from its product declarations).

The phase portraits, the overlays and the comparison grid have a fixed layout computed when they are drawn
(`tippe_bif.plots._layout`: cheaper than a layout engine); a caller who changes their limits or texts afterwards
gives the Figure a layout engine again (see there).

Note: ``tippe_bif.plots.stability_chart`` is the figure function; import the module of the same name with
``importlib.import_module("tippe_bif.plots.stability_chart")`` (or ``from tippe_bif.plots.stability_chart import
...``).  Nothing here imports the physics (`tippe_bif.model`, `tippe_bif.analysis`) or writes files.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from typing import Any

from tippe_bif.curve import Curve, CurvePoint, curves_from_docs
from tippe_bif.plots._common import (
    DEFAULT_WINDOW,
    L_LABEL,
    LAMBDA_LABEL,
    MODEL_COLORS,
    THETA_LABEL,
    TIME_LABEL,
    W_LABEL,
    _finite_runs,
)
from tippe_bif.plots.comparison import comparison_grid, overlay_models
from tippe_bif.plots.lambda_continuation import bifurcation_diagram
from tippe_bif.plots.portraits import phase_portrait
from tippe_bif.plots.stability_chart import boundary_family, stability_chart
from tippe_bif.plots.validation import time_series
from tippe_bif.stored import ProductError, ProductFolder


def renderer(name: str, modules: Sequence[str]) -> Callable[..., Any]:
    """The renderer named "<module>:render_<figure>": module one of `modules` (modules of this package: the study
    passes the renderer list made from its product declarations, `tippe_bif.study.products.RENDER_MODULES`) or,
    for extensions and tests, any importable module; ValueError if unknown."""
    module_name, _, function = name.partition(":")
    if not module_name or not function.startswith("render"):
        raise ValueError(f"unknown renderer {name!r}; expected '<module>:render_...' with module in {tuple(modules)}")
    dotted = f"tippe_bif.plots.{module_name}" if module_name in modules else module_name
    try:
        module = importlib.import_module(dotted)
    except ImportError:
        raise ValueError(f"unknown renderer {name!r}: no module {dotted}") from None
    fn = getattr(module, function, None)
    if fn is None:
        raise ValueError(f"unknown renderer {name!r}")
    return fn


__all__ = [
    "DEFAULT_WINDOW",
    "LAMBDA_LABEL",
    "L_LABEL",
    "TIME_LABEL",
    "MODEL_COLORS",
    "THETA_LABEL",
    "W_LABEL",
    "ProductError",
    "ProductFolder",
    "Curve",
    "CurvePoint",
    "_finite_runs",
    "bifurcation_diagram",
    "boundary_family",
    "comparison_grid",
    "curves_from_docs",
    "overlay_models",
    "phase_portrait",
    "renderer",
    "stability_chart",
    "time_series",
]
