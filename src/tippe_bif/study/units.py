"""The results of a run's work units, as the tasks read them.

The runner collects every planned task's units (`TaskSpec.units`), runs them through `tippe_bif.execution`
and hands the results over with `provide`.  A task then calls ``result(unit)``: the prepared result, or, when the
task is called on its own (a test, an interactive session), the unit computed here in-process and remembered for
the rest of the run.  `clear` is called by the runner at the start and end of a run.  A staged task (an adaptive
map) asks `provided` which results are in when it plans its next units.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from tippe_bif.execution import Unit

_RESULTS: dict[str, Any] = {}


def provide(units: Sequence[Unit], results: Sequence[Any]) -> None:
    for unit, value in zip(units, results, strict=True):
        _RESULTS[unit.key] = value


def provided(unit: Unit) -> bool:
    """Whether the unit's result is at hand (provided by the runner or computed here): a staged task plans its
    next units from the results it has."""
    return unit.key in _RESULTS


def result(unit: Unit) -> Any:
    key = unit.key
    if key not in _RESULTS:
        _RESULTS[key] = unit.run()
    return _RESULTS[key]


def clear() -> None:
    _RESULTS.clear()
