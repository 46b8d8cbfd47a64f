"""The study file: a YAML mapping describing one analysis, validated into a `Study`.

A study file looks like this (every key except ``name`` is optional; shown values are defaults
unless marked)::

    name: paper                 # required; output goes to <output.folder>/<name>/
    description: free text      # optional
    top:                        # the physical top (ranges from tippe_bif.model.parameters)
      alpha: 0.2                #   a/R,        in (0, 1)
      mu: 2.25                  #   m R^2 / A,  in (0, inf)
      rho: 0.07                 #   sigma/R,    in [0, 1)
      eps: 0.05                 #   friction,   in [0, inf)
    models: [viscous, dry, contensou]     # subset of MODEL_NAMES, no repeats
    lambdas: [0.6, 0.9, 1.1, 1.5]         # per-lambda analyses; each in (0, 2]   (no default)
    lambda_range: {min: 0.6, max: 1.5, points: 91}   # or step: 0.01 instead of points (no default)
    window: {W_min: -5, W_max: 5, theta_min: 0.05, theta_max: 3.0916}   # theta_max default pi - 0.05
    compute: [phase_portraits, comparison]   # or a mapping {phase_portraits: true, ...}
    lambda_continuation: {jellett_L: [0.5, 1.0]}   # needed by compute.lambda_continuation
    parameter_chart: {x: {name: alpha, min: 0.005, max: 0.5, n: 41}, y: {name: lam, ...}, L: null}
                                # the classification over a plane of two top parameters (compute.parameter_chart)
    numerics:
      grid: [81, 81]            # (nW, ntheta) sample grid of the (W, theta) window
      ds: null                  # continuation step control (null: adaptive defaults), ds_min <= ds <= ds_max
      ds_min: null
      ds_max: null
      max_points: null
      amplitude: paper          # paper | theta | energy | action
    output: {folder: results, formats: [png, pdf], dpi: 150}
    execution: {workers: 2, scheduler: "tcp://host:8786"}   # optional: where the work units run (default:
                                # all local cores; workers: 1 = in-process; scheduler: a Dask cluster);
                                # the command line's --workers / --scheduler take precedence; retries: 1
                                # (default) = a unit whose worker process died is run once more

At least one of ``lambdas`` and ``lambda_range`` is required.  ``compute`` lists the outputs;
items left unset get a default that depends on what the study provides:

* per-lambda items ``phase_portraits``, ``equilibria``, ``nutation_boundaries``: on when
  ``lambdas`` is given; ``comparison``: on when ``lambdas`` is given and there are >= 2 models;
* ``stability_chart``: on when ``lambda_range`` is given;
* ``lambda_continuation``: on when ``lambda_range`` and ``lambda_continuation.jellett_L`` are given;
* ``validation`` (full simulations, expensive): off;
* ``boundary_topology`` (transitions of the nutation boundaries over ``lambda_range``): off; needs ``lambda_range``.
* ``outcome_map`` (full simulations, one per map cell): on when the ``outcome_map`` section is given; a study
  with only an outcome map needs neither ``lambdas`` nor ``lambda_range``.
* ``parameter_chart`` (the classification of tops over a plane of two parameters): on when the ``parameter_chart``
  section is given; like the outcome map it needs neither ``lambdas`` nor ``lambda_range``.

With the list form, exactly the listed items are on.  Asking for an item whose input is missing is
an error (e.g. ``compute.lambda_continuation`` without ``lambda_range``).  These rules are declared with each
product (`tippe_bif.study.contract.Product`: ``default``, ``needs``, ``step_control``); the compute section
(`Compute`, `COMPUTE_ITEMS`) is made here from the product list `tippe_bif.study.products.PRODUCTS`.

Modules: `tippe_bif.study.sections` (the sections), `tippe_bif.study.spec` (`StudySpec`: the study without its
compute rules, what the products read), `tippe_bif.study.keys` (errors naming a key), this module (the compute
section and `Study`, from the product list) and `tippe_bif.study.loader` (YAML -> `Study`, one-line errors).

Unknown keys are errors (with a "did you mean" suggestion); numbers are not parsed from strings,
booleans are not numbers, integers are accepted where a real number is expected.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, get_args

from pydantic import BaseModel, Field, create_model, model_validator

from tippe_bif.study.keys import _did_you_mean, _KeyError, _short
from tippe_bif.study.products import PRODUCTS, TASKS
from tippe_bif.study.sections import (
    AMPLITUDES,
    DPI_LIMITS,
    FORMATS,
    GRID_LIMITS,
    MAP_AXIS_NAMES,
    MAP_CELLS_LIMIT,
    MAX_POINTS_LIMIT,
    PAGE_FORMAT,
    PHYSICAL_AXIS_NAMES,
    REFINE_LEVELS_LIMIT,
    SLUG_PATTERN,
    ChartAxis,
    Execution,
    LambdaContinuation,
    LambdaRange,
    MapAxis,
    Numerics,
    OutcomeMap,
    Output,
    ParameterChart,
    PhysicalTopSpec,
    Refine,
    Top,
    Validation,
    ValidationStart,
    Window,
    _Section,
)
from tippe_bif.study.spec import StudySpec

COMPUTE_ITEMS: tuple[str, ...] = tuple(TASKS)
# the compute items that continue curves with step control of their own (numerics.ds etc. would not reach them)
OWN_STEP_CONTROL_ITEMS = tuple(p.name for p in PRODUCTS if p.step_control == "own")
# the compute items whose continuations take numerics.ds, ds_min, ds_max, max_points
CURVE_ITEMS = tuple(p.name for p in PRODUCTS if p.step_control == "study")


class _ComputeBase(_Section):
    """Which outputs to produce: one optional flag per product.  None = not set by the user; Study resolves it."""

    @model_validator(mode="before")
    @classmethod
    def _from_list(cls, data):
        if isinstance(data, list):
            out = {}
            for i, item in enumerate(data):
                if not isinstance(item, str):
                    raise _KeyError(f"[{i}]", f"expected an output name; got {_short(item)}", join="")
                if item not in COMPUTE_ITEMS:
                    raise _KeyError(
                        f"[{i}]",
                        f"unknown output {item!r}{_did_you_mean(item, COMPUTE_ITEMS)}; "
                        f"allowed: {', '.join(COMPUTE_ITEMS)}",
                        join="",
                    )
                if item in out:
                    raise _KeyError(f"[{i}]", f"{item!r} is listed twice", join="")
                out[item] = True
            return {k: (k in out) for k in COMPUTE_ITEMS}
        return data

    def enabled(self) -> list[str]:
        return [k for k in COMPUTE_ITEMS if getattr(self, k)]


if TYPE_CHECKING:
    Compute = _ComputeBase
else:  # one field per product, in the order of the product list
    Compute = create_model(
        "Compute",
        __base__=_ComputeBase,
        __module__=__name__,
        **{name: (bool | None, None) for name in COMPUTE_ITEMS},
    )


class Study(StudySpec):
    """One validated study, its compute items resolved.  See the module docstring for the file format."""

    compute: Compute = Field(default_factory=lambda: Compute())

    @model_validator(mode="after")
    def _resolve(self):
        phys = self.top.physical_top()
        resolved = {
            p.name: (p.default(self) if getattr(self.compute, p.name) is None else getattr(self.compute, p.name))
            for p in PRODUCTS
        }
        for product in PRODUCTS:
            lacking = product.needs(self) if resolved[product.name] else None
            if lacking is not None:
                raise _KeyError(*lacking)
        if self.outcome_map is not None and phys is None:
            for axis in ("x", "y"):
                if getattr(self.outcome_map, axis).name in PHYSICAL_AXIS_NAMES:
                    raise _KeyError(
                        f"outcome_map.{axis}.name",
                        f"{getattr(self.outcome_map, axis).name!r} needs a top in SI units (top.physical); "
                        "use spin / tilt for a dimensionless top",
                    )
        if self.validation is not None and not resolved["validation"]:
            raise _KeyError("validation", "is used by compute.validation only, which is off; add it to compute")
        if self.numerics.step_control():
            key = next(k for k in ("ds", "ds_min", "ds_max", "max_points") if getattr(self.numerics, k) is not None)
            own = [item for item in OWN_STEP_CONTROL_ITEMS if resolved[item]]
            if own:
                raise _KeyError(
                    f"numerics.{key}",
                    f"does not reach {', '.join(own)} (its continuation has step control of its own); remove it, "
                    "or compute that item in a study of its own",
                )
            if not any(resolved[item] for item in CURVE_ITEMS):
                raise _KeyError(
                    f"numerics.{key}",
                    f"only continuations use it, and none of the computed items continues a curve (those that do: "
                    f"{', '.join(CURVE_ITEMS)}); remove it",
                )
        object.__setattr__(self, "compute", Compute(**resolved))
        return self


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The section model inside a field's annotation (``X``, ``X | None``, ``list[X] | None``), if any."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _section_models(model: type[BaseModel], prefix: str = "") -> dict[str, type[BaseModel]]:
    out: dict[str, type[BaseModel]] = {}
    for name, info in model.model_fields.items():
        section = _model_in(info.annotation)
        if section is not None:
            out[prefix + name] = section
            out.update(_section_models(section, f"{prefix}{name}."))
    return out


# every section of a study file by its dotted key (the items of a list section under the list's key, e.g.
# "validation.starts"), read off the models themselves: the loader's "unknown key" messages list its keys
SECTIONS: dict[str, type[BaseModel]] = _section_models(Study)


__all__ = [
    "AMPLITUDES",
    "COMPUTE_ITEMS",
    "CURVE_ITEMS",
    "DPI_LIMITS",
    "FORMATS",
    "GRID_LIMITS",
    "MAP_AXIS_NAMES",
    "MAP_CELLS_LIMIT",
    "MAX_POINTS_LIMIT",
    "OWN_STEP_CONTROL_ITEMS",
    "PAGE_FORMAT",
    "PHYSICAL_AXIS_NAMES",
    "REFINE_LEVELS_LIMIT",
    "SECTIONS",
    "SLUG_PATTERN",
    "ChartAxis",
    "Compute",
    "Execution",
    "LambdaContinuation",
    "LambdaRange",
    "MapAxis",
    "Numerics",
    "OutcomeMap",
    "Output",
    "ParameterChart",
    "PhysicalTopSpec",
    "Refine",
    "Study",
    "StudySpec",
    "Top",
    "Validation",
    "ValidationStart",
    "Window",
    "_KeyError",
    "_did_you_mean",
    "_short",
]
