"""Running a study: loop over models x lambda, dispatch one task per `compute` item, write results.

Task interface
--------------
A task is a function ``task(study, model, lam) -> TaskOutput`` registered under the name of a
`compute` item, together with its *scope*, which decides what the runner passes:

=================  ==============================  ===============================================
scope              called                          model / lam received
=================  ==============================  ===============================================
``model_lambda``   once per model and per lambda   a model name / a value of ``study.lambdas``
``model``          once per model                  a model name / None (the task uses lambda_range)
``lambda``         once per lambda                 None (the task loops over study.models) / lambda
``study``          once per run, after the others  None / None (the task loops over both itself)
=================  ==============================  ===============================================

`TaskOutput.tables` maps a table name to tidy rows (a list of flat dicts, one per point); the
runner prepends the ``model`` and ``lam`` columns it passed (unless the rows already carry them)
and concatenates the rows of all calls into ``<table>.csv``.  `TaskOutput.figures` maps a figure
file stem (a slug, unique in the run) to a zero-argument callable returning a matplotlib Figure;
the runner saves it as ``figures/<stem>.<fmt>`` for every format in ``study.output.formats``.
`TaskOutput.notes` are one-line remarks (a model without equilibria, points dropped because they
were not finite, ...) collected into ``run.json`` under ``notes``.
A task may also return a ``(rows, figures)`` pair; the rows then form the table named after the task.

No NaN or infinity reaches a CSV: a non-finite number left in a row by a task is written as an
empty cell and counted in a note (the tasks themselves filter non-finite points and say so).

The real tasks live in `tippe_bif.study.tasks` (registry `TASKS`); they import the physics lazily,
so the runner, the CLI and the study files work, and are tested, without it (tests inject a
registry of fake tasks).  ``TaskSpec.requires`` names what a task needs: ``"name"`` for
``tippe_bif.name``, or ``"package.module:name"``; `check_physics` checks every planned task's
needs before anything is computed.

Output layout and atomicity
---------------------------
Results go to ``<root>/<study.name>/`` where root is ``out_dir`` or ``study.output.folder``.
The root is checked for writability before anything is computed.  The whole run is written into a
hidden temporary sibling ``<root>/.<name>.partial-XXXX/``; only when every task has succeeded and
every file is written is it swapped in: the old ``<name>/`` is renamed to ``.<name>.old-XXXX``,
the new folder renamed to ``<name>/``, and the old one deleted.  A failing (or interrupted) run
deletes its temporary folder and leaves ``<name>/`` exactly as it was.  Only a hard kill during
the two renames (microseconds) can leave the previous results under ``.<name>.old-XXXX``; a hard
kill during computation leaves a stale ``.<name>.partial-XXXX`` that can be deleted.

Files: ``<table>.csv`` (deterministic: identical runs give byte-identical CSVs),
``figures/*.png|pdf`` and ``run.json`` (the normalised study, versions, timings).
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import shutil
import sys
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Literal

from tippe_bif.interrupt import clear as clear_interrupt
from tippe_bif.interrupt import interrupt_pending
from tippe_bif.study.io import (
    _fsync_dir,
    ordered_columns,
    prepare_output_root,
    save_figure_atomic,
    write_csv_atomic,
    write_run_record,
)
from tippe_bif.study.loader import OutputFolderError
from tippe_bif.study.schema import COMPUTE_ITEMS, Study

Scope = Literal["model_lambda", "model", "lambda", "study"]
_STEM = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.=-]*$")


class PhysicsUnavailable(RuntimeError):
    """A task needs a physics function that the package does not provide (yet)."""


class TaskError(RuntimeError):
    """A task raised; the message names the task, model and lambda.  `original` is the exception."""

    def __init__(self, label: str, original: BaseException):
        super().__init__(f"{label}: {type(original).__name__}: {original}")
        self.label = label
        self.original = original


@dataclass
class TaskOutput:
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    figures: dict[str, Callable[[], Any]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class TaskSpec:
    fn: Callable[[Study, str | None, float | None], Any]
    scope: Scope = "model_lambda"
    requires: tuple[str, ...] = ()  # what the task calls: "name" (tippe_bif.name) or "pkg.module:name"


@dataclass(frozen=True)
class ProgressEvent:
    index: int  # 1-based
    total: int
    task: str
    model: str | None
    lam: float | None
    phase: Literal["start", "done"]
    seconds: float = 0.0

    @property
    def label(self) -> str:
        return task_label(self.task, self.model, self.lam)


@dataclass
class RunResult:
    out_dir: Path
    files: list[str]
    tables: dict[str, int]
    timings: list[dict[str, Any]]
    seconds: float
    notes: list[str] = field(default_factory=list)


def task_label(task: str, model: str | None, lam: float | None) -> str:
    parts = [p for p in (model, None if lam is None else f"lam={lam:g}") if p]
    return f"{task} ({', '.join(parts)})" if parts else task


# ---------------------------------------------------------------------------------------------
# the loop


def plan_tasks(
    study: Study, tasks: Mapping[str, TaskSpec | Callable]
) -> list[tuple[str, TaskSpec, str | None, float | None]]:
    """The ordered list of (name, spec, model, lam) calls for the enabled compute items."""
    specs = {}
    for name in study.enabled_outputs():
        if name not in tasks:
            raise KeyError(f"no task registered for compute item {name!r}")
        spec = tasks[name]
        specs[name] = spec if isinstance(spec, TaskSpec) else TaskSpec(spec)
    plan = []
    lambdas = study.lambdas or []
    for model in study.models:
        for lam in lambdas:
            plan += [(n, s, model, lam) for n, s in specs.items() if s.scope == "model_lambda"]
        plan += [(n, s, model, None) for n, s in specs.items() if s.scope == "model"]
    for lam in lambdas:
        plan += [(n, s, None, lam) for n, s in specs.items() if s.scope == "lambda"]
    plan += [(n, s, None, None) for n, s in specs.items() if s.scope == "study"]
    return plan


def _coerce(name: str, result: Any) -> TaskOutput:
    if isinstance(result, TaskOutput):
        return result
    if isinstance(result, tuple) and len(result) == 2:
        rows, figures = result
        return TaskOutput(tables={name: list(rows)}, figures=dict(figures or {}))
    raise TypeError(f"task {name!r} returned {type(result).__name__}; expected TaskOutput or (rows, figures)")


def _prefixed(rows: Sequence[Mapping[str, Any]], model: str | None, lam: float | None) -> list[dict]:
    out = []
    for row in rows:
        head: dict[str, Any] = {}
        if model is not None and "model" not in row:
            head["model"] = model
        if lam is not None and "lam" not in row:
            head["lam"] = lam
        head.update(row)
        out.append(head)
    return out


def _finite_cells(table: str, rows: list[dict]) -> str | None:
    """Replace non-finite floats by None (an empty cell) in place; a note if there were any."""
    bad = 0
    for row in rows:
        for k, v in row.items():
            if isinstance(v, float) or type(v).__module__ == "numpy":
                try:
                    fv = float(v)
                except (TypeError, ValueError):
                    continue
                if not math.isfinite(fv):
                    row[k] = None
                    bad += 1
    return f"{table}.csv: {bad} non-finite value(s) written as empty cells" if bad else None


def _union_columns(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    cols = ordered_columns(rows)
    front = [c for c in ("model", "lam") if c in cols]
    return front + [c for c in cols if c not in front]


def _swap_in(tmp: Path, final: Path) -> None:
    old = None
    if final.exists() or final.is_symlink():
        old = final.parent / f".{final.name}.old-{uuid.uuid4().hex[:8]}"
        os.rename(final, old)
    try:
        os.rename(tmp, final)
    except BaseException:
        if old is not None:
            os.rename(old, final)
        raise
    _fsync_dir(final.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def check_output(study: Study, out_dir: str | os.PathLike | None = None) -> Path:
    """Check (and create) the output root; return the final results folder <root>/<name>."""
    root = prepare_output_root(out_dir if out_dir is not None else study.output.folder)
    final = root / study.name
    if (final.exists() or final.is_symlink()) and not final.is_dir():
        raise OutputFolderError(f"{final}: exists and is not a folder; refusing to replace it")
    return final


def run_study(
    study: Study,
    out_dir: str | os.PathLike | None = None,
    progress: Callable[[ProgressEvent], None] | None = None,
    *,
    tasks: Mapping[str, TaskSpec | Callable] | None = None,
    study_file: str | os.PathLike | None = None,
) -> RunResult:
    """Run every enabled compute item of the study and write <root>/<name>/ atomically.

    out_dir overrides study.output.folder (the *root*; results go to out_dir/<name>).  tasks
    replaces the default registry `TASKS` (tests inject fakes).  Raises OutputFolderError before
    computing if the root is unusable, TaskError if a task fails (previous results untouched).
    """
    registry = TASKS if tasks is None else tasks
    plan = plan_tasks(study, registry)
    final = check_output(study, out_dir)
    check_physics(plan)
    _clear_task_caches()
    started = datetime.now(timezone.utc)
    t_run = time.perf_counter()
    tmp = final.parent / f".{study.name}.partial-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        tables: dict[str, list[dict]] = {}
        figure_files: list[str] = []
        timings: list[dict[str, Any]] = []
        notes: list[str] = []
        total = len(plan)
        for i, (name, spec, model, lam) in enumerate(plan, start=1):
            if progress:
                progress(ProgressEvent(i, total, name, model, lam, "start"))
            t0 = time.perf_counter()
            try:
                out = _coerce(name, spec.fn(study, model, lam))
                for table, rows in out.tables.items():
                    tables.setdefault(table, []).extend(_prefixed(rows, model, lam))
                for stem, make in out.figures.items():
                    figure_files += _save_figure(tmp, stem, make, study, figure_files)
                notes += [f"{task_label(name, model, lam)}: {n}" for n in out.notes]
            except (KeyboardInterrupt, PhysicsUnavailable, OutputFolderError):
                raise
            except Exception as exc:
                if interrupt_pending():  # Ctrl-C that a library turned into another exception
                    clear_interrupt()
                    raise KeyboardInterrupt from exc
                raise TaskError(task_label(name, model, lam), exc) from exc
            dt = time.perf_counter() - t0
            timings.append({"task": name, "model": model, "lam": lam, "seconds": round(dt, 6)})
            if progress:
                progress(ProgressEvent(i, total, name, model, lam, "done", dt))
        files = []
        for table in sorted(tables):
            if not _STEM.match(table):
                raise ValueError(f"table name {table!r} is not a safe file name")
            rows = tables[table]
            note = _finite_cells(table, rows)
            if note:
                notes.append(note)
            write_csv_atomic(tmp / f"{table}.csv", rows, _union_columns(rows))
            files.append(f"{table}.csv")
        files += figure_files
        seconds = time.perf_counter() - t_run
        extra = {
            "started_at": started.isoformat(timespec="seconds"),
            "total_seconds": round(seconds, 6),
            "files": files + ["run.json"],
            "tables": {t: len(r) for t, r in sorted(tables.items())},
            "notes": notes,
        }
        if study_file is not None:
            extra["study_file"] = os.fspath(study_file)
            try:
                extra["study_sha256"] = hashlib.sha256(Path(study_file).read_bytes()).hexdigest()
            except OSError:
                pass
        write_run_record(tmp / "run.json", study=study.normalised(), timings=timings, extra=extra)
        files.append("run.json")
        _swap_in(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        _clear_task_caches()
    return RunResult(final, files, {t: len(r) for t, r in tables.items()}, timings, seconds, notes)


def _save_figure(tmp: Path, stem: str, make: Callable[[], Any], study: Study, existing: list[str]) -> list[str]:
    if not _STEM.match(stem):
        raise ValueError(f"figure name {stem!r} is not a safe file name")
    if any(f.startswith(f"figures/{stem}.") for f in existing):
        raise ValueError(f"figure name {stem!r} is used twice")
    folder = tmp / "figures"
    folder.mkdir(exist_ok=True)
    fig = make()
    written = []
    try:
        for fmt in study.output.formats:
            save_figure_atomic(fig, folder / f"{stem}.{fmt}", dpi=study.output.dpi, fmt=fmt)
            written.append(f"figures/{stem}.{fmt}")
    finally:
        plt = sys.modules.get("matplotlib.pyplot")  # only figures made by pyplot need closing
        if plt is not None:
            plt.close(fig)
    return written


# ---------------------------------------------------------------------------------------------
# physics availability


def _clear_task_caches() -> None:
    tasks = sys.modules.get("tippe_bif.study.tasks")
    if tasks is not None:
        tasks.clear_cache()


def resolve_requirement(req: str) -> Callable:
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


def check_physics(plan) -> None:
    """PhysicsUnavailable, before anything is computed, if a planned task needs a missing function."""
    missing, broken = [], []
    for req in dict.fromkeys(r for _, spec, _, _ in plan for r in spec.requires):
        try:
            resolve_requirement(req)
        except PhysicsUnavailable as exc:
            name = req.replace(":", ".") if ":" in req else f"tippe_bif.{req}"
            (broken if "could not be imported" in str(exc) else missing).append((name, str(exc)))
    if broken:
        raise PhysicsUnavailable(broken[0][1] + ", needed by the study")
    if missing:
        names = ", ".join(n for n, _ in missing)
        raise PhysicsUnavailable(f"this version of the package does not provide {names}, needed by the study")


from tippe_bif.study.tasks import TASKS  # noqa: E402  (the registry of real tasks; imports runner's types)

assert set(TASKS) == set(COMPUTE_ITEMS)
