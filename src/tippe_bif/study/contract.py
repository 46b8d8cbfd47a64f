"""What a study task is and returns: the types shared by the runner and the product modules.

This module imports neither the runner nor the products, so both import it and neither imports the other.
See `tippe_bif.study.products` for how to add a product with these types.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from tippe_bif.execution import Unit

Scope = Literal["model_lambda", "model", "lambda", "study"]


class PhysicsUnavailable(RuntimeError):
    """A task needs a physics function that the package does not provide (yet)."""


@dataclass(frozen=True)
class FigureSpec:
    """A figure drawn from stored products: the renderer ``"<plots module>:render_..."`` and its JSON arguments."""

    renderer: str
    args: Mapping[str, Any] = field(default_factory=dict)


@dataclass
class TaskOutput:
    """What one task call returns.

    tables    table name -> tidy rows (flat dicts); concatenated over the calls into ``<table>.csv``
    products  file name under ``products/`` ending in ``.json`` (JSON-like data) or ``.npz`` (name -> array)
    figures   figure file stem -> `FigureSpec`; rendered from the stored products only
    notes     one-line remarks for run.json and the console
    """

    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    figures: dict[str, FigureSpec] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    products: dict[str, Any] = field(default_factory=dict)


# fn(study, model, lam) and units(study, model, lam); which arguments are None depends on the scope
TaskFn = Callable[..., Any]
UnitsFn = Callable[..., "list[Unit]"]


@dataclass(frozen=True)
class TaskSpec:
    """A registered compute item: its task function, scope, needs and (optionally) its work units.

    fn(study, model, lam) -> TaskOutput, called per scope (see `tippe_bif.study.runner`).
    requires: what it calls, "name" (``tippe_bif.name``) or "package.module:name"; checked before computing.
    units(study, model, lam) -> [Unit]: the expensive, independent pieces of the call, run beforehand by the
    execution layer (in parallel, cached); fn then reads their results with `tippe_bif.study.units.result`.
    staged: the units depend on earlier units' results (an adaptive map): after each batch has run, the runner
    calls units again (it sees the results through `tippe_bif.study.units.provided`) and runs the units it has
    not seen, until none is new.
    """

    fn: TaskFn
    scope: Scope = "model_lambda"
    requires: tuple[str, ...] = ()
    units: UnitsFn | None = None
    staged: bool = False


def resolve_requirement(req: str) -> Callable[..., Any]:
    """The callable named by a TaskSpec requirement; PhysicsUnavailable (one line) if it is missing.

    "name" is ``tippe_bif.name``; "pkg.module:name" is imported from that module.
    """
    import importlib

    module_name, _, attr = req.rpartition(":") if ":" in req else ("tippe_bif", ":", req)
    dotted = f"{module_name}.{attr}"
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and (module_name == exc.name or module_name.startswith(exc.name + ".")):
            raise PhysicsUnavailable(
                f"this version of the package does not provide {dotted} (no module {module_name})"
            ) from None
        raise PhysicsUnavailable(f"{module_name} could not be imported: {type(exc).__name__}: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - a broken module is reported, not raised as a traceback
        raise PhysicsUnavailable(f"{module_name} could not be imported: {type(exc).__name__}: {exc}") from None
    fn = getattr(module, attr, None)
    if fn is None:
        raise PhysicsUnavailable(f"this version of the package does not provide {dotted}")
    return fn


def physics(req: str) -> Callable[..., Any]:
    """The physics function a unit calls (same names as `TaskSpec.requires`)."""
    return resolve_requirement(req)


__all__ = [
    "FigureSpec",
    "PhysicsUnavailable",
    "Scope",
    "TaskOutput",
    "TaskSpec",
    "Unit",
    "physics",
    "resolve_requirement",
]
