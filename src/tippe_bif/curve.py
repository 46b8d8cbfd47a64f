"""The traced curve: one frozen type from the analyses to the stored products and the figures.

`Curve` is a curve of the slow (W, Theta) plane or a family continued in a parameter, with a stability flag on
every point and its special points (`CurvePoint`, AUTO labels LP, BP, HB, UZ, EP), each of which knows its
position on the curve's arrays (``index``).  The analyses build it (`tippe_bif.display.CurveBranch` is the same
type with its notebook display), the study stores it as a JSON document (`Curve.to_doc`) and the figures and the
explorer read it back (`Curve.from_doc`).  Both types are frozen and built with keywords only; the arrays are
read-only, so a changed curve is a new one (`dataclasses.replace`).

Imports nothing of the package but `tippe_bif.stored` (numpy only), so that the figures, which may not import
the physics, read the same type the physics writes.

Stored curve document (the format of every traced curve in ``products/``)::

    {"kind": "equilibria", "closed": false, "stop_reasons": [...],
     "lam": [...] (families only), "W": [...], "theta": [...], "stable": [true, ...],
     "special_points": [{"label": "LP", "lam": ..., "L": ..., "W": ..., "theta": ..., "test_value": ...,
                         "note": "", "index": 12, "stability_change": ""}]}

A special point's keys are those of its fields that are set (``lam`` and ``L`` only on families).  Non-finite
numbers are stored as null and read back as NaN (the figures split polylines there).  What the document does
not hold (the law, the parameters, the indicators, the varied parameter) is not read back: ``model`` and
``vary`` are "" and the dictionaries empty.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from tippe_bif.stored import plain

CURVE_ARRAYS = ("lam", "W", "theta")  # per-point coordinates, in the order they are stored (lam: families only)
POINT_FIELDS = ("label", "lam", "L", "W", "theta", "test_value", "note", "index", "stability_change")


def frozen_array(values: Any, dtype: type) -> np.ndarray:
    """A read-only copy (the caller's array stays writable and cannot change the curve behind its back)."""
    out: np.ndarray = np.array(values, dtype=dtype)
    out.setflags(write=False)
    return out


def _num(value: Any) -> float:
    return float("nan") if value is None else float(value)


def _same(a: Any, b: Any) -> bool:
    """Equal values, arrays by value and NaN equal to NaN (a stored NaN reads back as NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if a is None or b is None:
            return False
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f" == b.dtype.kind))
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def _same_fields(a: Any, b: Any, base: type) -> bool:
    if not isinstance(b, base):
        return NotImplemented
    return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))


def value_span(values: Any) -> str:
    a = np.asarray(values, dtype=float)
    return f"{a.min():.4g}..{a.max():.4g}" if a.size and np.isfinite(a).any() else "-"


@dataclass(frozen=True, kw_only=True, eq=False)
class CurvePoint:
    """A labelled point: AUTO label, position, the test-function value there, and a note.

    index: its position on its curve's arrays (-1 for a point that belongs to no curve, e.g. the codimension-2
    points of a stability chart); stability_change: "stable -> unstable", "unstable -> stable" or "" (along
    increasing index); parameters: every parameter there (a family continued in any parameter).
    """

    label: str
    W: float
    theta: float
    test_value: float = 0.0
    note: str = ""
    lam: float | None = None
    L: float | None = None
    index: int = -1
    stability_change: str = ""
    parameters: Mapping[str, float] = field(default_factory=dict)

    def __eq__(self, other: object) -> bool:
        return _same_fields(self, other, CurvePoint)

    def to_doc(self) -> dict[str, Any]:
        """The stored document of the point (the fields of POINT_FIELDS that are set)."""
        return {k: plain(getattr(self, k)) for k in POINT_FIELDS if getattr(self, k) is not None}

    @classmethod
    def from_doc(cls, doc: Mapping[str, Any]) -> CurvePoint:
        """The point of a stored document (missing numbers: NaN; missing lam, L: None; missing index: -1)."""
        return cls(
            label=str(doc.get("label", "")),
            W=_num(doc.get("W")),
            theta=_num(doc.get("theta")),
            test_value=_num(doc.get("test_value")),
            note=str(doc.get("note", "")),
            lam=_num(doc["lam"]) if "lam" in doc else None,
            L=_num(doc["L"]) if "L" in doc else None,
            index=int(doc.get("index", -1)),
            stability_change=str(doc.get("stability_change", "")),
        )


@dataclass(frozen=True, kw_only=True, repr=False, eq=False)
class Curve:
    """One traced curve of the slow plane (or a family continued in lam or another parameter), with per-point
    stability.

    kind: "equilibria", "nutation boundary", "no-slip curve", "nullcline dW=0", "nullcline dTheta=0" or
    "rolling family"; model: the friction law; W, theta, stable (and lam for a family): one value per point;
    special_points: each with its ``index`` on these arrays; stop_reasons: why each end stopped; closed: a closed
    loop; params: the fixed parameters; indicators: per-point test functions the flag comes from (sigma,
    growth, flux); vary, values: the continued parameter and its value on every point (families only).
    """

    kind: str
    model: str = ""
    W: np.ndarray
    theta: np.ndarray
    stable: np.ndarray
    special_points: Sequence[CurvePoint] = ()  # stored as a tuple
    stop_reasons: Sequence[Any] = ()  # stored as a tuple
    closed: bool = False
    lam: np.ndarray | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    indicators: Mapping[str, np.ndarray] = field(default_factory=dict)
    vary: str = ""
    values: np.ndarray | None = None

    def __post_init__(self) -> None:
        put = object.__setattr__  # frozen: the normalised fields are set once, here
        for name in ("W", "theta", "lam", "values"):
            value = getattr(self, name)
            if value is not None:
                put(self, name, frozen_array(value, float))
        put(self, "stable", frozen_array(self.stable, bool))
        put(self, "special_points", tuple(self.special_points))
        put(self, "stop_reasons", tuple(self.stop_reasons))
        put(self, "indicators", {k: frozen_array(v, float) for k, v in self.indicators.items()})
        n = len(self.W)
        for name in ("theta", "stable", "lam", "values"):
            value = getattr(self, name)
            if value is not None and value.shape != (n,):
                raise ValueError(f"{name}: {value.shape[0] if value.ndim else 0} values for {n} points of W")

    def __len__(self) -> int:
        return len(self.W)

    def __eq__(self, other: object) -> bool:
        return _same_fields(self, other, Curve)

    def __repr__(self) -> str:  # a notebook cell shows the curve's summary, not its arrays
        lam = f", lam {value_span(self.lam)}" if self.lam is not None else ""
        labels = ", ".join(sp.label for sp in self.special_points)
        return (
            f"{type(self).__name__}({self.kind!r}, {self.model!r}, {len(self)} points, W {value_span(self.W)}, theta "
            f"{value_span(self.theta)}{lam}, {int(np.sum(self.stable))} stable, special [{labels}], "
            f"stops {[str(r) for r in self.stop_reasons]}{', closed' if self.closed else ''})"
        )

    def point_at(self, sp: CurvePoint) -> int | None:
        """The index of special point `sp` on this curve's arrays, None when it has none (index -1 or out of
        range)."""
        return sp.index if 0 <= sp.index < len(self) else None

    def to_doc(self) -> dict[str, Any]:
        """The stored JSON document of the curve (see the module docstring)."""
        doc: dict[str, Any] = {
            "kind": str(self.kind),
            "closed": bool(self.closed),
            "stop_reasons": [str(r) for r in self.stop_reasons],
        }
        for name in CURVE_ARRAYS:
            values = getattr(self, name)
            if values is not None:
                doc[name] = plain(values)
        doc["stable"] = [bool(v) for v in self.stable]
        doc["special_points"] = [sp.to_doc() for sp in self.special_points]
        return doc

    @classmethod
    def from_doc(cls, doc: Mapping[str, Any]) -> Any:
        """The curve of a stored document (an instance of `cls`: `Curve`, or `CurveBranch` for its display)."""
        W = _floats(doc.get("W"))
        return cls(
            kind=str(doc.get("kind", "")),
            W=W,
            theta=_floats(doc.get("theta")),
            stable=np.array([bool(v) for v in doc.get("stable", [True] * len(W))], dtype=bool),
            lam=_floats(doc["lam"]) if doc.get("lam") is not None else None,
            special_points=tuple(CurvePoint.from_doc(sp) for sp in doc.get("special_points", [])),
            stop_reasons=tuple(str(r) for r in doc.get("stop_reasons", [])),
            closed=bool(doc.get("closed", False)),
        )


def _floats(values: Sequence[Any] | None) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in (values or [])], dtype=float)


def curves_from_docs(docs: Sequence[Mapping[str, Any]]) -> list[Curve]:
    """The stored curve documents of a product as curves."""
    return [Curve.from_doc(d) for d in docs]


def curve_docs(curves: Sequence[Curve]) -> list[dict[str, Any]]:
    """The stored documents of traced curves."""
    return [c.to_doc() for c in curves]


__all__ = ["CURVE_ARRAYS", "POINT_FIELDS", "Curve", "CurvePoint", "curve_docs", "curves_from_docs"]
