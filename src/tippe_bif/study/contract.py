"""What a data product is: the `Product` declaration, the results of its work units, and what it returns.

A product is one declared object (`Product`): its compute item's name and scope, the work units it needs, how it
assembles their results (received as an argument, `Results`), the plots modules that draw its figures, and the
rules of its compute item (when it is on by default, what it needs, whether the study's step control reaches it).
The runner (`tippe_bif.study.runner`) plans, runs and assembles every enabled product; `compute_product` does the
same for one product in this process (tests, notebooks).  This module imports neither the runner, the schema nor
the products, so all of them import it.  See `tippe_bif.study.products` for how to add a product.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from tippe_bif.execution import Unit

Scope = Literal["model_lambda", "model", "lambda", "study"]
StepControl = Literal["study", "own", "none"]


@dataclass(frozen=True)
class FigureSpec:
    """A figure drawn from stored products: the renderer ``"<plots module>:render_..."`` and its JSON arguments."""

    renderer: str
    args: Mapping[str, Any] = field(default_factory=dict)


@dataclass
class TaskOutput:
    """What one product call returns.

    tables    table name -> tidy rows (flat dicts); concatenated over the calls into ``<table>.csv``
    products  file name under ``products/`` ending in ``.json`` (JSON-like data) or ``.npz`` (name -> array)
    figures   figure file stem -> `FigureSpec`; rendered from the stored products only
    notes     one-line remarks for run.json and the console
    """

    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    figures: dict[str, FigureSpec] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    products: dict[str, Any] = field(default_factory=dict)


class MissingResult(LookupError):
    """A product asked for the result of a work unit that was not run (its units did not declare it)."""

    def __init__(self, unit: Unit):
        super().__init__(
            f"no result for the work unit {unit.label or unit.key!r} (key {unit.key}): it was not among the units "
            "declared and run; declare it in the product's units"
        )
        self.unit = unit


class Results:
    """The results of a run's work units, by unit (by its key): ``results[unit]``; MissingResult if absent.

    ``unit in results`` tells a staged product (an adaptive map) which results are in when it plans its next units.
    """

    def __init__(self) -> None:
        self._by_key: dict[str, Any] = {}

    def add(self, units: Sequence[Unit], values: Sequence[Any]) -> None:
        for unit, value in zip(units, values, strict=True):
            self._by_key[unit.key] = value

    def __getitem__(self, unit: Unit) -> Any:
        try:
            return self._by_key[unit.key]
        except KeyError:
            raise MissingResult(unit) from None

    def __contains__(self, unit: object) -> bool:
        return isinstance(unit, Unit) and unit.key in self._by_key

    def __len__(self) -> int:
        return len(self._by_key)

    def __repr__(self) -> str:
        return f"Results({len(self._by_key)} units)"


# units(study, model, lam) [+ results for a staged product] -> [Unit]; assemble(study, model, lam, results) ->
# TaskOutput; which of model and lam are None depends on the scope (see tippe_bif.study.runner)
UnitsFn = Callable[..., "list[Unit]"]
AssembleFn = Callable[..., Any]
# rules of the compute item, called with the study being validated (its sections parsed, compute not yet resolved)
DefaultRule = Callable[[Any], bool]
NeedsRule = Callable[[Any], "tuple[str, str] | None"]


def _off(study: Any) -> bool:
    return False


def _needs_nothing(study: Any) -> tuple[str, str] | None:
    return None


@dataclass(frozen=True)
class Product:
    """One data product: the compute item ``name`` and everything the runner and the schema need to know of it.

    scope         how often it is called (``model_lambda``, ``model``, ``lambda``, ``study``; see the runner)
    assemble      assemble(study, model, lam, results) -> TaskOutput: tables, products, figure specs, notes, from
                  ``results[unit]`` (MissingResult if a unit was not declared); cheap, in the main process
    units         units(study, model, lam) -> [Unit]: the expensive, independent pieces, run beforehand by
                  `tippe_bif.execution` (in parallel, cached, de-duplicated by key); None: no units
    staged        the units are planned from earlier results (an adaptive map): units(study, model, lam, results)
                  is called again after each batch until it declares no unit that is new
    renderers     the `tippe_bif.plots` modules its FigureSpecs name (the renderer list is made from these)
    default       default(study) -> whether the item is on when ``compute`` leaves it unset
    needs         needs(study) -> (key, message) of the first input the item lacks, or None; checked when it is on
    step_control  "study": its continuations take numerics.ds etc.; "own": it continues curves with step control
                  of its own (numerics.ds is refused); "none": it continues no curve
    """

    name: str
    scope: Scope
    assemble: AssembleFn
    units: UnitsFn | None = None
    staged: bool = False
    renderers: tuple[str, ...] = ()
    default: DefaultRule = _off
    needs: NeedsRule = _needs_nothing
    step_control: StepControl = "study"

    def __repr__(self) -> str:
        return f"Product({self.name!r}, scope={self.scope!r}{', staged' if self.staged else ''})"

    def plan(self, study: Any, model: str | None, lam: float | None, results: Results) -> list[Unit]:
        """The units of one call (a staged product plans them from the results so far)."""
        if self.units is None:
            return []
        if self.staged:
            return list(self.units(study, model, lam, results))
        return list(self.units(study, model, lam))


def product_of(name: str, declared: Product | Callable[..., Any]) -> Product:
    """A Product as given, or a bare function fn(study, model, lam) -> TaskOutput wrapped as one (scope model_lambda,
    no units): what tests and extensions may register."""
    if isinstance(declared, Product):
        return declared
    if not callable(declared):
        raise TypeError(f"compute item {name!r}: expected a Product or a function, got {type(declared).__name__}")

    def assemble(study: Any, model: str | None, lam: float | None, results: Results) -> Any:
        return declared(study, model, lam)

    return Product(name, "model_lambda", assemble)


def compute_product(
    product: Product, study: Any, model: str | None = None, lam: float | None = None
) -> TaskOutput | Any:
    """One product's call, on its own: its units run in this process (a staged product's batches until none is new),
    then assembled.  For tests and notebooks; a study run goes through `tippe_bif.study.run_study`, which runs the
    units of every product once, in parallel, with a cache."""
    results = Results()
    seen: set[str] = set()
    while True:
        batch = [u for u in _distinct(product.plan(study, model, lam, results)) if u.key not in seen]
        if not batch:
            break
        seen.update(u.key for u in batch)
        results.add(batch, [u.run() for u in batch])
        if not product.staged:
            break
    return product.assemble(study, model, lam, results)


def _distinct(units: Iterable[Unit]) -> list[Unit]:
    return list({u.key: u for u in units}.values())


# ---------------------------------------------------------------------------------------------- rules
# (the compute item rules most products share; a product may give any function of the study instead)
def with_lambdas(study: Any) -> bool:
    """On by default when the study gives a ``lambdas`` list."""
    return study.lambdas is not None


def with_range(study: Any) -> bool:
    """On by default when the study gives a ``lambda_range``."""
    return study.lambda_range is not None


def needs_lambdas(name: str) -> NeedsRule:
    """The rule of a per-lambda item: it needs a ``lambdas`` list."""

    def needs(study: Any) -> tuple[str, str] | None:
        if study.lambdas is None:
            return f"compute.{name}", "needs a 'lambdas' list (it is a per-lambda analysis)"
        return None

    return needs


def needs_range(name: str) -> NeedsRule:
    """The rule of an item continued over ``lambda_range``."""

    def needs(study: Any) -> tuple[str, str] | None:
        if study.lambda_range is None:
            return f"compute.{name}", "needs 'lambda_range' {min, max, points or step}"
        return None

    return needs


__all__ = [
    "FigureSpec",
    "MissingResult",
    "Product",
    "Results",
    "Scope",
    "StepControl",
    "TaskOutput",
    "Unit",
    "compute_product",
    "needs_lambdas",
    "needs_range",
    "product_of",
    "with_lambdas",
    "with_range",
]
