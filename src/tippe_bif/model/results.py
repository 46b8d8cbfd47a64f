"""The reading of a frozen result type as the dict it replaced: ``r["W"]``, ``dict(r)``, ``r.get("upright")``.

Results of the public API are frozen dataclasses with documented attribute names and a short repr (no whole
arrays).  Some of them were plain dicts before; `ResultMapping` lets those keep their old reading as a read-only
mapping of their `_mapping_keys()`, with a dict's equality (``th == {"upright": ..., "inverted": ...}``).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import fields
from typing import Any

import numpy as np


class ResultMapping(Mapping[str, Any]):
    """Mixin of a frozen dataclass (declared with ``eq=False``, to keep Mapping's dict-like equality)."""

    def _mapping_keys(self) -> tuple[str, ...]:
        return tuple(f.name for f in fields(self))  # type: ignore[arg-type]

    def __getitem__(self, key: str) -> Any:
        if key not in self._mapping_keys():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._mapping_keys())

    def __len__(self) -> int:
        return len(self._mapping_keys())


def short(value: Any) -> str:
    """A value for a repr: a number to 6 digits, an array as its shape, anything else as repr."""
    if value is None:
        return "None"
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    if isinstance(value, np.ndarray):
        return f"array{value.shape}" if value.ndim else f"{float(value):.6g}"
    if isinstance(value, (list, tuple)):
        return f"[{len(value)}]"
    return repr(value)
