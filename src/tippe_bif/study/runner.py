"""Running a study: plan the calls, run their work units, assemble the products, render the figures, write.

Product interface
-----------------
A product is declared as a `Product` under the name of its `compute` item (see `tippe_bif.study.contract` and,
for the real ones and how to add one, `tippe_bif.study.products`).  Its *scope* decides what the runner passes:

=================  ==============================  ===============================================
scope              called                          model / lam received
=================  ==============================  ===============================================
``model_lambda``   once per model and per lambda   a model name / a value of ``study.lambdas``
``model``          once per model                  a model name / None (the task uses lambda_range)
``lambda``         once per lambda                 None (the task loops over study.models) / lambda
``study``          once per run, after the others  None / None (the task loops over both itself)
=================  ==============================  ===============================================

A run goes, one named step each (`run_study`): plan (`plan_tasks`) -> every call's work units (`Product.units`),
de-duplicated and run by `tippe_bif.execution` (`_run_units`: serial, local processes or a Dask cluster; each
finished unit cached under ``<root>/.<name>.cache/`` so that a killed run resumes; a *staged* product, an adaptive
map, is asked for its next units after each batch, planned from the results so far, until it declares none that
is new) -> the products assembled in plan order from the results, which are passed to them (`_assemble`: cheap) ->
tables, products and the figure list written, figures rendered from the written products (`_write_files`;
`tippe_bif.study.render`, the same code as ``tippe-bif render``) -> run.json and the explorer page
(`_write_record`) -> swap-in -> cache deleted.

`TaskOutput.tables` maps a table name to tidy rows (a list of flat dicts, one per point); the
runner prepends the ``model`` and ``lam`` columns it passed (unless the rows already carry them)
and concatenates the rows of all calls into ``<table>.csv``.  `TaskOutput.products` are written under
``products/`` (the same file from two tasks must have the same content).  `TaskOutput.figures` maps a figure
file stem (a slug, unique in the run) to a `FigureSpec`; the figure is saved as ``figures/<stem>.<fmt>`` for
every format in ``study.output.formats``.  `TaskOutput.notes` are one-line remarks (a model without
equilibria, points dropped because they were not finite, ...) collected into ``run.json`` under ``notes``.
A task may also return a ``(rows, figures)`` pair; the rows then form the table named after the task.

No NaN or infinity reaches a CSV: a non-finite number left in a row by a task is written as an
empty cell and counted in a note (the tasks themselves filter non-finite points and say so).

A product imports the physics it calls, so a missing function is an ImportError when the package is imported,
not a surprise in the middle of a run.  Tests inject a registry of fake products (``tasks=``: name -> `Product`, or
a bare function fn(study, model, lam) -> TaskOutput) and renderers need not exist for them.

Output layout and atomicity
---------------------------
Results go to ``<root>/<study.name>/`` where root is ``out_dir`` or ``study.output.folder``.
The root is checked for writability before anything is computed.  The whole run is written into a
hidden temporary sibling ``<root>/.<name>.partial-XXXX/``; only when every task has succeeded and
every file is written is it swapped in: the old ``<name>/`` is renamed to ``.<name>.old-XXXX``,
the new folder renamed to ``<name>/``, and the old one deleted.  A failing (or interrupted) run
deletes its temporary folder and leaves ``<name>/`` exactly as it was (the unit cache stays, so the
next run resumes).  Only a hard kill during the two renames (microseconds) can leave the previous results
under ``.<name>.old-XXXX``; a hard kill during computation leaves a stale ``.<name>.partial-XXXX-pPID``, which
the next run of the study deletes (`clean_stale_partials`: only folders whose process, on this machine, is gone,
so two runs at once do not disturb each other).

Files: ``<table>.csv`` (deterministic: identical runs give byte-identical CSVs, whatever the executor),
``products/`` (the data products and ``figures.json``, deterministic too), ``figures/*.png|pdf``,
``run.log`` (one line per task with its time), ``run.json`` (the normalised study, versions, files, notes) and
``timings.json`` (platform, start time, timings, how the units ran: kept apart so that run.json does not change
from one run to the next; run.log and timings.json are not committed with the shipped results).
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import re
import shutil
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Literal

from tippe_bif.atomic import fsync_dir
from tippe_bif.execution import (
    ExecutionSettings,
    Unit,
    UnitError,
    UnitProgress,
    UnitsReport,
    WorkerDied,
    clear_cache,
    run_units,
)
from tippe_bif.interrupt import clear as clear_interrupt
from tippe_bif.interrupt import interrupt_pending
from tippe_bif.model.parameters import small_eps_note
from tippe_bif.stored import product_bytes
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput, product_of
from tippe_bif.study.io import (
    ordered_columns,
    prepare_output_root,
    write_bytes_atomic,
    write_csv_atomic,
    write_run_record,
    write_text_atomic,
)
from tippe_bif.study.loader import OutputFolderError
from tippe_bif.study.products import TASKS
from tippe_bif.study.render import FIGURE_LIST, INDEX, render_figures, wants_page
from tippe_bif.study.schema import Study

logger = logging.getLogger(__name__)  # (`log` in run_study is the run's run.log)

_STEM = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.=-]*$")
_PRODUCT = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.=-]*(/[A-Za-z0-9][A-Za-z0-9_.=-]*)*\.(json|npz)$")


class TaskError(RuntimeError):
    """A task raised; the message names the task, model and lambda.  `original` is the exception."""

    def __init__(self, label: str, original: BaseException):
        super().__init__(f"{label}: {type(original).__name__}: {original}")
        self.label = label
        self.original = original


@dataclass(frozen=True)
class ProgressEvent:
    """What the runner reports: a task starting or done, work units finishing, figures rendered.

    phase "start"/"done": task `index` of `total` (seconds: its compute time, units included);
    "units": `index` of `total` work units finished (`task` is the last unit's label, seconds the elapsed
    time, eta the estimated seconds left); "render": figure `index` of `total` drawn (`task` is its stem).
    """

    index: int  # 1-based
    total: int
    task: str
    model: str | None
    lam: float | None
    phase: Literal["start", "done", "units", "render"]
    seconds: float = 0.0
    eta: float | None = None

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
    executor: str = ""
    units_computed: int = 0
    units_stored: int = 0


def task_label(task: str, model: str | None, lam: float | None) -> str:
    parts = [p for p in (model, None if lam is None else f"lam={lam:g}") if p]
    return f"{task} ({', '.join(parts)})" if parts else task


# ---------------------------------------------------------------------------------------------
# the loop


Call = tuple[str, Product, "str | None", "float | None"]  # (compute item, product, model, lam)


def plan_tasks(study: Study, tasks: Mapping[str, Product | Callable]) -> list[Call]:
    """The ordered list of (name, product, model, lam) calls for the enabled compute items."""
    specs: dict[str, Product] = {}
    for name in study.enabled_outputs():
        if name not in tasks:
            raise KeyError(f"no product registered for compute item {name!r}")
        specs[name] = product_of(name, tasks[name])
    plan: list[Call] = []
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
    fsync_dir(final.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def check_output(study: Study, out_dir: str | os.PathLike | None = None) -> Path:
    """Check (and create) the output root; return the final results folder <root>/<name>."""
    root = prepare_output_root(out_dir if out_dir is not None else study.output.folder)
    final = root / study.name
    if (final.exists() or final.is_symlink()) and not final.is_dir():
        raise OutputFolderError(f"{final}: exists and is not a folder; refusing to replace it")
    return final


_PARTIAL_PID = re.compile(r"-p(\d+)$")


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def clean_stale_partials(root: Path, name: str) -> list[Path]:
    """Delete the ``.<name>.partial-*`` folders a killed run left in root (its process is gone); the ones deleted.
    A folder without the owner's pid (written before pids were recorded) is stale by definition."""
    removed = []
    for folder in root.glob(f".{name}.partial-*"):
        m = _PARTIAL_PID.search(folder.name)
        if m is not None and (int(m.group(1)) == os.getpid() or _process_alive(int(m.group(1)))):
            continue
        shutil.rmtree(folder, ignore_errors=True)
        logger.info("removed %s, left by a run that was killed", folder)
        removed.append(folder)
    return removed


def run_study(
    study: Study,
    out_dir: str | os.PathLike | None = None,
    progress: Callable[[ProgressEvent], None] | None = None,
    *,
    tasks: Mapping[str, Product | Callable] | None = None,
    study_file: str | os.PathLike | None = None,
    execution: ExecutionSettings | None = None,
) -> RunResult:
    """Run every enabled compute item of the study and write <root>/<name>/ atomically.

    out_dir overrides study.output.folder (the *root*; results go to out_dir/<name>).  tasks
    replaces the default products `TASKS` (tests inject fakes).  execution: where the work units run
    (default: the study's ``execution`` section, else all local cores).  Raises OutputFolderError before
    computing if the root is unusable, TaskError if a product fails (previous results untouched).
    """
    plan = plan_tasks(study, TASKS if tasks is None else tasks)
    final = check_output(study, out_dir)
    settings = execution if execution is not None else study_execution(study)
    started = datetime.now(timezone.utc)
    t_run = time.perf_counter()
    clean_stale_partials(final.parent, study.name)
    tmp = final.parent / f".{study.name}.partial-{uuid.uuid4().hex[:8]}-p{os.getpid()}"
    cache_dir = final.parent / f".{study.name}.cache"
    tmp.mkdir()
    log = _RunLog(tmp / "run.log", progress)
    try:
        units = _run_units(plan, study, settings, cache_dir, log)
        out = _assemble(plan, study, units, log)
        files = _write_files(tmp, study, out, settings, log)
        seconds = time.perf_counter() - t_run
        extra = _record_extra(study, out, units.report, settings, files, started, seconds, study_file)
        files += _write_record(tmp, study, out, extra, files, seconds, log)
        _swap_in(tmp, final)
    except BaseException:
        log.close()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    clear_cache(cache_dir)
    result = RunResult(final, files, {t: len(r) for t, r in out.tables.items()}, out.timings, seconds, out.notes)
    report = units.report
    if report is not None:
        result.executor, result.units_computed = report.executor, report.computed
        result.units_stored = report.distinct - report.computed
    return result


@dataclass
class _UnitsRun:
    """What the units step hands on: the results (passed to the products), the executor's report, and per planned
    call the compute time of the units it was the first to declare."""

    results: Results
    report: UnitsReport | None
    seconds: list[float]


def _run_units(plan: list[Call], study: Study, settings: ExecutionSettings, cache_dir: Path, log: _RunLog) -> _UnitsRun:
    """Step 1: the work units of every call, de-duplicated by key (a curve shared by several products runs once),
    run by the execution layer; a staged product's next units after each batch, until none is new."""
    results = Results()
    units_of: list[list[Unit]] = []
    all_units: list[Unit] = []
    for name, product, model, lam in plan:
        with _task_errors(name, model, lam):
            declared = product.plan(study, model, lam, results)
        units_of.append(declared)
        all_units += declared
    if logger.isEnabledFor(logging.INFO):
        distinct = len({u.key for u in all_units})
        logger.info(
            "%s: %d calls, %d work units (%d distinct) scheduled %s",
            study.name,
            len(plan),
            len(all_units),
            distinct,
            settings.describe(),
        )
        for u in all_units:
            logger.debug("unit %s", u.label or u.key)
    report = None
    batch = list(all_units)
    while batch:
        try:
            done = run_units(batch, settings, cache_dir=cache_dir, progress=log.units)
        except UnitError as exc:
            if isinstance(exc.original, (KeyboardInterrupt, OutputFolderError)):
                raise exc.original from None
            if interrupt_pending():
                clear_interrupt()
                raise KeyboardInterrupt from exc
            raise TaskError(exc.label, exc.original) from exc.original
        except WorkerDied as exc:  # more often than the study's execution.retries
            raise TaskError("work units", exc) from None
        for death in done.worker_deaths:
            log.line(death)
        results.add(batch, done.results)
        report = done if report is None else _merged(report, done)
        # a staged product (an adaptive map) plans its next units from the results so far
        batch = _next_batch(plan, study, units_of, {u.key for u in all_units}, results)
        all_units += batch
    return _UnitsRun(results, report, _first_seen_seconds(units_of, all_units, report))


@dataclass
class _Assembled:
    """The products' outputs gathered over the calls: tables (rows), product files (bytes), the figure list."""

    tables: dict[str, list[dict]] = field(default_factory=dict)
    products: dict[str, bytes] = field(default_factory=dict)
    figures: list[dict[str, Any]] = field(default_factory=list)
    timings: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _assemble(plan: list[Call], study: Study, units: _UnitsRun, log: _RunLog) -> _Assembled:
    """Step 2: each call assembled from the unit results passed to it, in plan order: tables, products, figures."""
    out = _Assembled()
    regime = small_eps_note({m: study.top.eps_for(m) for m in study.models})
    if regime:  # said once per run, before the products (issue 18)
        out.notes.append(regime)
        log.line(f"note: {regime}")
    total = len(plan)
    for i, (name, product, model, lam) in enumerate(plan, start=1):
        log.event(ProgressEvent(i, total, name, model, lam, "start"))
        t0 = time.perf_counter()
        with _task_errors(name, model, lam):
            got = _coerce(name, product.assemble(study, model, lam, units.results))
            for table, rows in got.tables.items():
                out.tables.setdefault(table, []).extend(_prefixed(rows, model, lam))
            _collect_products(out.products, got.products)
            _collect_figures(out.figures, got.figures)
            out.notes += [f"{task_label(name, model, lam)}: {n}" for n in got.notes]
        dt = time.perf_counter() - t0 + units.seconds[i - 1]
        out.timings.append({"task": name, "model": model, "lam": lam, "seconds": round(dt, 6)})
        log.event(ProgressEvent(i, total, name, model, lam, "done", dt))
    return out


def _write_files(tmp: Path, study: Study, out: _Assembled, settings: ExecutionSettings, log: _RunLog) -> list[str]:
    """Step 3: the tables, the product files and the figure list into the run folder; then the figures, drawn from
    the files just written.  The files written, relative to the folder."""
    files = []
    for table in sorted(out.tables):
        if not _STEM.match(table):
            raise ValueError(f"table name {table!r} is not a safe file name")
        rows = out.tables[table]
        note = _finite_cells(table, rows)
        if note:
            out.notes.append(note)
        write_csv_atomic(tmp / f"{table}.csv", rows, _union_columns(rows))
        files.append(f"{table}.csv")
    for rel, data in out.products.items():
        path = tmp / "products" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(path, data)
        files.append(f"products/{rel}")
    if out.figures:
        (tmp / "products").mkdir(exist_ok=True)
        write_bytes_atomic(tmp / FIGURE_LIST, product_bytes(FIGURE_LIST, out.figures))
        files.append(FIGURE_LIST)
        t_fig = time.perf_counter()
        with _task_errors("figures", None, None):
            files += render_figures(tmp, out.figures, study, on_figure=log.figure, workers=settings.resolved_workers())
        log.line(f"{len(out.figures)} figures drawn in {time.perf_counter() - t_fig:.2f} s")
    return files


def _record_extra(
    study: Study,
    out: _Assembled,
    report: UnitsReport | None,
    settings: ExecutionSettings,
    files: list[str],
    started: datetime,
    seconds: float,
    study_file: str | os.PathLike | None,
) -> dict[str, Any]:
    """Step 4a: what run.json records beside the study and the timings (the volatile parts go to timings.json)."""
    extra: dict[str, Any] = {
        "started_at": started.isoformat(timespec="seconds"),
        "total_seconds": round(seconds, 6),
        "execution": {
            "executor": report.executor if report else "none (no work units)",
            "units": report.distinct if report else 0,
            "units_computed": report.computed if report else 0,
            "units_from_cache": (report.distinct - report.computed) if report else 0,
            "units_seconds": round(report.elapsed, 6) if report else 0.0,
            **_throughput(report),
            "retries": settings.retries,
            # each process that computed units (over all batches): how many, its peak resident memory (MB)
            "workers": _worker_usage(report),
            "worker_deaths": report.worker_deaths if report else [],  # survived: the units were run again
        },
        "files": files + ["run.log", "timings.json", "run.json"],
        "tables": {t: len(r) for t, r in sorted(out.tables.items())},
        "notes": out.notes,
    }
    physical = study.top.physical_top()
    if physical is not None:  # both forms of a top given in SI units, with its eps per law
        extra["physical_top"] = physical.as_dict() | {"eps_by_model": {m: physical.eps_for(m) for m in study.models}}
    if study_file is not None:
        extra["study_file"] = os.fspath(study_file)
        try:
            extra["study_sha256"] = hashlib.sha256(Path(study_file).read_bytes()).hexdigest()
        except OSError:
            pass
    return extra


def _write_record(
    tmp: Path, study: Study, out: _Assembled, extra: dict[str, Any], files: list[str], seconds: float, log: _RunLog
) -> list[str]:
    """Step 4b: the explorer page (from the products written and this run's record), run.log closed, run.json (and
    timings.json) written.  The files added."""
    page = None
    if wants_page(study):
        from tippe_bif._version import __version__
        from tippe_bif.explorer import explorer_page

        extra["files"] = [*files, "run.log", "timings.json", "run.json", INDEX]
        with _task_errors("explorer page", None, None):
            page = explorer_page(tmp, {"tippe_bif_version": __version__, "study": study.normalised()} | extra)
    log.line(f"finished in {seconds:.2f} s")
    log.close()
    write_run_record(tmp / "run.json", study=study.normalised(), timings=out.timings, extra=extra)
    added = ["run.log", "timings.json", "run.json"]
    if page is not None:
        write_text_atomic(tmp / INDEX, page)
        added.append(INDEX)
    return added


def study_execution(study: Study) -> ExecutionSettings:
    """The study file's ``execution`` section as settings (workers None = all cores)."""
    section = getattr(study, "execution", None)
    if section is None:
        return ExecutionSettings()
    return ExecutionSettings(workers=section.workers, scheduler=section.scheduler, retries=section.retries)


class _task_errors:
    """Context: an exception of a product becomes TaskError(label); interrupts pass through."""

    def __init__(self, name: str, model: str | None, lam: float | None):
        self.label = task_label(name, model, lam)

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, exc, tb) -> Literal[False]:
        if exc is None or isinstance(exc, (KeyboardInterrupt, OutputFolderError, TaskError)):
            return False
        if not isinstance(exc, Exception):
            return False
        if interrupt_pending():  # Ctrl-C that a library turned into another exception
            clear_interrupt()
            raise KeyboardInterrupt from exc
        raise TaskError(self.label, exc) from exc


def _throughput(report: UnitsReport | None) -> dict[str, float]:
    """Compute time summed over the units computed by this run (each unit's own wall time in its worker: core
    seconds) and the units per core second."""
    if report is None:
        return {}
    core = sum(dt for dt, stored in zip(report.seconds, report.from_cache) if not stored)
    return {
        "units_core_seconds": round(core, 3),
        "units_per_core_second": round(report.computed / core, 4) if core > 0 else 0.0,
    }


def _next_batch(
    plan: list[Call], study: Study, units_of: list[list[Unit]], seen: set[str], results: Results
) -> list[Unit]:
    """The units the staged products declare now that were not run yet (appended to each call's declared units)."""
    batch: list[Unit] = []
    for k, (name, product, model, lam) in enumerate(plan):
        if not product.staged:
            continue
        with _task_errors(name, model, lam):
            declared = product.plan(study, model, lam, results)
        for unit in declared:
            if unit.key not in seen:
                seen.add(unit.key)
                units_of[k].append(unit)
                batch.append(unit)
    return batch


def _worker_usage(report: UnitsReport | None) -> list[dict[str, Any]]:
    """The report's workers, one entry per process however many batches it ran (units added, peak RSS the largest;
    getrusage's peak in the worker, MB)."""
    usage: dict[Any, dict[str, Any]] = {}
    for w in report.workers if report else []:
        u = usage.setdefault(w.worker, {"worker": w.worker, "units": 0, "peak_rss_mb": 0.0})
        u["units"] += w.units
        u["peak_rss_mb"] = max(u["peak_rss_mb"], round(w.peak_rss_mb, 1))
    return list(usage.values())


def _merged(first: UnitsReport, then: UnitsReport) -> UnitsReport:
    """Two batches of units as one report: lists concatenated (results in the order the units were run), counts
    and times added, the executor's description kept (field by field, so a field added to UnitsReport merges too)."""
    import dataclasses

    merged: dict[str, Any] = {}
    for f in dataclasses.fields(UnitsReport):
        a, b = getattr(first, f.name), getattr(then, f.name)
        merged[f.name] = a if isinstance(a, str) else a + b
    return UnitsReport(**merged)


def _first_seen_seconds(units_of: list[list[Unit]], all_units: list[Unit], report) -> list[float]:
    """Per planned call, the compute time of the units it was the first to declare."""
    if report is None:
        return [0.0] * len(units_of)
    seconds: dict[str, float] = {}
    for u, dt in zip(all_units, report.seconds):  # a repeated unit carries 0.0: keep its first (real) time
        seconds[u.key] = max(dt, seconds.get(u.key, 0.0))
    seen: set[str] = set()
    out = []
    for declared in units_of:
        total = 0.0
        for u in declared:
            if u.key not in seen:
                seen.add(u.key)
                total += seconds.get(u.key, 0.0)
        out.append(total)
    return out


def _collect_products(products: dict[str, bytes], new: Mapping[str, Any]) -> None:
    for rel, data in new.items():
        if not _PRODUCT.match(rel) or ".." in rel.split("/"):
            raise ValueError(f"product name {rel!r} is not a safe relative file name ending in .json or .npz")
        content = product_bytes(rel, data)
        if rel in products and products[rel] != content:
            raise ValueError(f"product {rel!r} is written twice with different content")
        products[rel] = content


def _collect_figures(figure_list: list[dict[str, Any]], figures: Mapping[str, Any]) -> None:
    for stem, spec in figures.items():
        if not _STEM.match(stem):
            raise ValueError(f"figure name {stem!r} is not a safe file name")
        if any(entry["stem"] == stem for entry in figure_list):
            raise ValueError(f"figure name {stem!r} is used twice")
        if not isinstance(spec, FigureSpec):
            raise TypeError(
                f"figure {stem!r}: expected a FigureSpec (figures are drawn from stored products), "
                f"got {type(spec).__name__}"
            )
        figure_list.append({"stem": stem, "renderer": spec.renderer, "args": dict(spec.args)})


class _RunLog:
    """run.log in the run folder (always) and the caller's progress callback."""

    def __init__(self, path: Path, progress: Callable[[ProgressEvent], None] | None):
        self.path = path
        self.fh: Any = open(path, "w", encoding="utf-8")  # noqa: SIM115 - closed by close()
        self.progress = progress
        self.t0 = time.perf_counter()
        self.unit_lines_at = -1

    def line(self, text: str) -> None:
        if self.fh is not None:
            self.fh.write(f"[{time.perf_counter() - self.t0:8.2f} s] {text}\n")
            self.fh.flush()

    def event(self, ev: ProgressEvent) -> None:
        if ev.phase == "done":
            self.line(f"[{ev.index}/{ev.total}] {ev.label} done in {ev.seconds:.2f} s")
        if self.progress is not None:
            self.progress(ev)

    def units(self, p: UnitProgress) -> None:
        tenth = int(10 * p.done / max(p.total, 1))
        if tenth != self.unit_lines_at or p.done == p.total:  # at most ~11 log lines for any number of units
            self.unit_lines_at = tenth
            eta = "" if p.eta is None else f", about {p.eta:.0f} s left"
            stored = f" ({p.from_cache} from the cache of an interrupted run)" if p.from_cache else ""
            self.line(f"work units {p.done}/{p.total}{stored}: {p.label}{eta}")
        if self.progress is not None:
            self.progress(ProgressEvent(p.done, p.total, p.label, None, None, "units", p.elapsed, p.eta))

    def figure(self, index: int, total: int, stem: str) -> None:
        if self.progress is not None:
            self.progress(ProgressEvent(index, total, stem, None, None, "render"))

    def close(self) -> None:
        if self.fh is not None:
            self.fh.close()
            self.fh = None


__all__ = [
    "FigureSpec",
    "Product",
    "ProgressEvent",
    "RunResult",
    "TaskError",
    "TaskOutput",
    "check_output",
    "plan_tasks",
    "run_study",
    "study_execution",
]
