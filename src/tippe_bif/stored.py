"""The stored data products of a run: their file format, how they are written and read back.

Imports nothing of the package but numpy, so that both the study tasks (which write products) and the figures
(`tippe_bif.plots`, which read them and nothing else) use it.

A run folder holds the tables (``<table>.csv``) and, under ``products/``, the data products the figures are
drawn from: JSON documents (parameters, traced curves, charts) and ``.npz`` archives (field grids, time
series).  `ProductFolder` reads them; `plain` and `product_bytes` write them.  A traced curve's document is
written and read back by its type (`tippe_bif.curve.Curve.to_doc` / ``from_doc``, which documents the format).

Non-finite numbers are stored as null (`plain`).
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np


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


def plain(value: Any) -> Any:
    """A JSON-ready copy: numpy scalars and arrays as Python numbers and lists, non-finite floats as None."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f" and value.ndim == 1:  # the common case: a column of floats
            return [v if math.isfinite(v) else None for v in value.tolist()]
        return [plain(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _json_number(value)
    return value


def json_bytes(data: Any) -> bytes:
    """Deterministic JSON (keys in the given order, floats by repr, non-finite as null)."""
    return (json.dumps(plain(data), indent=1, ensure_ascii=False, allow_nan=False) + "\n").encode("utf-8")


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
