"""The stored data products of a run: their file format, how they are written and read back.

Imports nothing of the package but numpy, so that both the study tasks (which write products) and the figures
(`tippe_bif.plots`, which read them and nothing else) use it.

A run folder holds the tables (``<table>.csv``) and, under ``products/``, the data products the figures are
drawn from: JSON documents (parameters, traced curves, charts) and ``.npz`` archives (field grids, time
series).  `ProductFolder` reads them; `curves_from_data` turns the stored curve documents back into objects with
the attributes the figure functions read (``kind, W, theta, lam, stable, special_points, stop_reasons``).

Stored curve document (`curve_data` writes it from any traced branch)::

    {"kind": "equilibria", "closed": false, "stop_reasons": [...],
     "W": [...], "theta": [...], "lam": [...] (lambda-families only), "stable": [true, ...],
     "special_points": [{"label": "LP", "W": ..., "theta": ..., "lam": ..., "test_value": ..., "note": ""}]}

Non-finite numbers are stored as null and read back as NaN (the figures split polylines there).
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

CURVE_ARRAYS = ("lam", "L", "W", "theta")  # per-point arrays kept from a branch, when it has them
POINT_FIELDS = ("label", "lam", "L", "W", "theta", "test_value", "note", "index", "stability_change")


@dataclass
class StoredPoint:
    """A special point read back from a product."""

    label: str
    W: float = float("nan")
    theta: float = float("nan")
    lam: float = float("nan")
    test_value: float = float("nan")
    note: str = ""


@dataclass
class StoredCurve:
    """A traced curve read back from a product (the attributes the figures read)."""

    kind: str
    W: np.ndarray
    theta: np.ndarray
    stable: np.ndarray
    lam: np.ndarray | None = None
    special_points: list[StoredPoint] = field(default_factory=list)
    stop_reasons: list[str] = field(default_factory=list)
    closed: bool = False

    def __len__(self) -> int:
        return len(self.W)


def _floats(values: Sequence[Any] | None) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in (values or [])], dtype=float)


def _num(value: Any) -> float:
    return float("nan") if value is None else float(value)


def curves_from_data(docs: Sequence[Mapping[str, Any]]) -> list[StoredCurve]:
    """The stored curve documents as `StoredCurve` objects (see the module docstring for the format)."""
    out = []
    for d in docs:
        W = _floats(d.get("W"))
        out.append(
            StoredCurve(
                kind=str(d.get("kind", "")),
                W=W,
                theta=_floats(d.get("theta")),
                stable=np.array([bool(v) for v in d.get("stable", [True] * len(W))], dtype=bool),
                lam=_floats(d["lam"]) if d.get("lam") is not None else None,
                special_points=[
                    StoredPoint(
                        label=str(sp.get("label", "")),
                        W=_num(sp.get("W")),
                        theta=_num(sp.get("theta")),
                        lam=_num(sp.get("lam")),
                        test_value=_num(sp.get("test_value")),
                        note=str(sp.get("note", "")),
                    )
                    for sp in d.get("special_points", [])
                ],
                stop_reasons=[str(r) for r in d.get("stop_reasons", [])],
                closed=bool(d.get("closed", False)),
            )
        )
    return out


class ProductError(RuntimeError):
    """A stored product is missing or unreadable (the run folder is incomplete or from another version)."""


class ProductFolder:
    """Read access to the ``products/`` folder of one run: ``json(name)``, ``arrays(name)`` (names without suffix)."""

    def __init__(self, run_folder: str | os.PathLike):
        self.run_folder = Path(run_folder)
        self.root = self.run_folder / "products"

    def _path(self, name: str, suffix: str) -> Path:
        path = self.root / f"{name}{suffix}"
        if not path.is_file():
            raise ProductError(f"missing data product {path} (rerun the study with `tippe-bif run`)")
        return path

    def json(self, name: str) -> Any:
        with open(self._path(name, ".json"), encoding="utf-8") as fh:
            return json.load(fh)

    def arrays(self, name: str) -> dict[str, np.ndarray]:
        with np.load(self._path(name, ".npz"), allow_pickle=False) as data:
            return {k: np.asarray(data[k]) for k in data.files}


# ------------------------------------------------------------------------------------------------- writing
def _json_number(x: Any) -> float | None:
    value = float(x)
    return value if math.isfinite(value) else None


def _plain(value: Any) -> Any:
    """A JSON-ready copy: numpy scalars and arrays as Python numbers and lists, non-finite floats as None."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f" and value.ndim == 1:  # the common case: a column of floats
            return [v if math.isfinite(v) else None for v in value.tolist()]
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _json_number(value)
    return value


def curve_data(branch: Any) -> dict[str, Any]:
    """The stored document of one traced branch (any object with kind, W, theta, stable, special_points, ...)."""
    doc: dict[str, Any] = {
        "kind": str(getattr(branch, "kind", "")),
        "closed": bool(getattr(branch, "closed", False)),
        "stop_reasons": [str(r) for r in (getattr(branch, "stop_reasons", None) or [])],
    }
    for name in CURVE_ARRAYS:
        values = getattr(branch, name, None)
        if values is not None:
            doc[name] = _plain(np.asarray(values, dtype=float))
    stable = getattr(branch, "stable", None)
    if stable is not None:
        doc["stable"] = [bool(v) for v in np.asarray(stable, dtype=bool)]
    points = []
    for sp in getattr(branch, "special_points", None) or []:
        points.append({k: _plain(getattr(sp, k)) for k in POINT_FIELDS if getattr(sp, k, None) is not None})
    doc["special_points"] = points
    return doc


def json_bytes(data: Any) -> bytes:
    """Deterministic JSON (keys in the given order, floats by repr, non-finite as null)."""
    return (json.dumps(_plain(data), indent=1, ensure_ascii=False, allow_nan=False) + "\n").encode("utf-8")


def npz_bytes(arrays: Mapping[str, Any]) -> bytes:
    """A deterministic ``.npz`` (numpy's own format; fixed zip timestamps, so equal arrays give equal bytes)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(value), allow_pickle=False)
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


def product_bytes(name: str, data: Any) -> bytes:
    """The file content of product `name` (its suffix decides: ``.json`` or ``.npz``)."""
    if name.endswith(".json"):
        return json_bytes(data)
    if name.endswith(".npz"):
        return npz_bytes(data)
    raise ValueError(f"product {name!r}: the name must end in .json or .npz")


# The arrays of one validation start in the validation product (validation/<model>_lam<λ>.npz, prefixed s<k>_):
# the full motion per nutation period (_full), theta itself (_raw), the first- and second-order averaged runs.
VALIDATION_SERIES_KEYS = (
    "t_full",
    "W_full",
    "theta_full",
    "c_full",
    "E_full",
    "L_full",
    "t_raw",
    "theta_raw",
    "t_avg",
    "W_avg",
    "theta_avg",
    "c_avg",
    "E_avg",
    "L_avg",
    "W_avg2",
    "theta_avg2",
    "c_avg2",
)
