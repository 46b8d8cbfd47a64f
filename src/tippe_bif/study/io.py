"""Atomic file output: nothing is ever half-written.

Every writer here writes (through `tippe_bif.atomic.write_bytes_atomic`, the package's one atomic writer) to a temporary file in the destination folder, flushes and fsyncs it,
then `os.replace`s it onto the final name (atomic on POSIX and on Windows within one volume) and
fsyncs the folder.  A crash leaves either the old file or the new one, plus at worst a hidden
``.<name>.tmp-*`` file that is never mistaken for a result.

The runner additionally builds a whole run in a temporary sibling folder and swaps it in at the
end (see `tippe_bif.study.runner`), so a failed run never touches the previous results.

CSV files are *tidy* (one row per point, one column per variable) and deterministic: floats are
written with ``repr`` (shortest round-trip form), rows in the order given, ``\\n`` line ends, no
timestamps.  Timings and versions go into the JSON run record only.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import platform
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from tippe_bif.atomic import write_bytes_atomic, write_text_atomic
from tippe_bif.study.loader import OutputFolderError


def _cell(value: Any) -> str:
    """One CSV cell, deterministic: floats by repr, bools as true/false, None/NaN as empty."""
    kind = type(value)
    if kind is float:  # the common case first: a table is mostly floats
        return "nan" if math.isnan(value) else repr(value)
    if value is None:
        return ""
    if isinstance(value, np.generic):  # numpy scalars
        value = value.item()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value)
    return str(value)


def ordered_columns(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Every key of the rows, in order of first appearance."""
    return list(dict.fromkeys(key for row in rows for key in row))


def csv_text(rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> str:
    """Tidy CSV text: columns in the given order (default: order of first appearance)."""
    if columns is None:
        columns = ordered_columns(rows)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in columns])
    return buf.getvalue()


def write_csv_atomic(
    path: str | os.PathLike, rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None
) -> Path:
    return write_text_atomic(path, csv_text(rows, columns))


def save_figure_atomic(fig, path: str | os.PathLike, *, dpi: int = 150, fmt: str | None = None) -> Path:
    """Save a matplotlib Figure atomically; the format comes from fmt or the file suffix."""
    path = Path(path)
    fmt = fmt or path.suffix.lstrip(".").lower()
    metadata_ = {"pdf": {"CreationDate": None, "ModDate": None}, "png": {"Software": None}}.get(fmt)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata_)
    return write_bytes_atomic(path, buf.getvalue())


def write_json_atomic(path: str | os.PathLike, data: Any) -> Path:
    return write_text_atomic(path, json.dumps(data, indent=2, sort_keys=False, default=str) + "\n")


def library_versions() -> dict[str, str]:
    """Versions of the package and of the libraries that decide the numbers."""
    out = {"python": platform.python_version()}
    for dist in ("tippe_bif", "casadi", "numpy", "scipy", "matplotlib", "pydantic", "PyYAML"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


# Keys of a run record that change from one run of the same study to the next (times, the machine, how the units
# ran): they go to timings.json, which is not committed (.gitignore), so that rerunning a shipped study leaves the
# committed run.json unchanged.
VOLATILE_RECORD_KEYS = ("platform", "timings", "started_at", "total_seconds", "execution", "rendered")


def split_run_record(record: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(run.json part: what was run and with which versions; timings.json part: when, where, how long)."""
    stable = {k: v for k, v in record.items() if k not in VOLATILE_RECORD_KEYS}
    volatile = {k: v for k, v in record.items() if k in VOLATILE_RECORD_KEYS}
    return stable, volatile


def write_run_record(
    path: str | os.PathLike,
    *,
    study: Mapping[str, Any],
    timings: Iterable[Mapping[str, Any]],
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """The run record: run.json at `path` (the study as run (normalised), versions, files, notes) and, beside it,
    timings.json (platform, start time, the tasks' timings, how the work units ran; see VOLATILE_RECORD_KEYS)."""
    from tippe_bif._version import __version__

    record = {
        "tippe_bif_version": __version__,
        "versions": library_versions(),
        "platform": platform.platform(),
        "study": dict(study),
        "timings": list(timings),
    }
    if extra:
        record.update(extra)
    stable, volatile = split_run_record(record)
    write_json_atomic(Path(path).with_name(TIMINGS_FILE), volatile)
    return write_json_atomic(path, stable)


TIMINGS_FILE = "timings.json"


def prepare_output_root(folder: str | os.PathLike) -> Path:
    """Create the output folder if needed and prove it is writable; OutputFolderError otherwise.

    Called before any computation so that a long run cannot fail at the very end.
    """
    label = os.fspath(folder)
    root = Path(folder)
    if root.exists() and not root.is_dir():
        raise OutputFolderError(f"{label}: output folder is not a folder (a file of that name exists)")
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputFolderError(f"{label}: cannot create the output folder: {exc.strerror or exc}") from None
    try:
        fd, probe = tempfile.mkstemp(prefix=".tippe-bif-probe-", dir=root)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputFolderError(f"{label}: output folder is not writable: {exc.strerror or exc}") from None
    return root
