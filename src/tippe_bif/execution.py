"""The one place that fans work out: independent work units run in-process, on local processes or on a Dask cluster.

API
---
::

    from tippe_bif.execution import Unit, ExecutionSettings, run_units

    units = [Unit(simulate_cell, {"model": "dry", "lam": lam, "spin": n}, label=f"cell lam={lam:g}")
             for lam in lams for n in spins]
    report = run_units(units, ExecutionSettings(workers=4), cache_dir=Path("results/.atlas.cache"),
                       progress=lambda p: print(p.done, p.total, p.eta))
    report.results          # one result per unit, in the order of `units` (whatever finished first)

* A `Unit` is a *pure* function of picklable inputs: ``fn`` a module-level function (picklable by reference;
  CasADi objects are built inside it, in the worker), ``kwargs`` JSON-like values (str, int, float, bool,
  None, lists/tuples, dicts with str keys).  Its `key` is a hash of the function's qualified name, the kwargs
  and the package's code version (a hash of its source files), so a changed input or changed code never reuses
  a stored result.  Units with equal keys are computed once.
* `ExecutionSettings`: ``workers=1`` runs in this process (serial), ``workers=N`` on N local processes (loky's
  reusable process pool; on Linux its workers are forked from a forkserver that has imported the package once;
  idle workers are kept for `IDLE_SECONDS`, so that the next call -- a study's figures -- reuses them), ``workers=None`` on all cores;
  ``scheduler="tcp://host:8786"`` sends the units to an existing Dask distributed cluster (``dask scheduler`` /
  ``dask worker``) through ``dask.distributed.Client``.  ``retries`` (default 1): see "a worker dies".
* A worker ends with the run: a thread in it waits on the run's process (a pidfd) and ends the worker when it is
  gone, even killed by SIGKILL; a unit in progress is abandoned (its result would have no reader).
* A worker dies (SIGKILL, the OOM killer, a segfault): every worker notes the unit it is running (a file of its
  pid in a scratch folder), so the parent knows which units were on a worker; those units are run again on a
  fresh pool, up to ``retries`` times each, then `WorkerDied` "a worker died (signal 9) while running one of:
  <labels>".  The results are those of an undisturbed run; `UnitsReport.worker_deaths` says what happened.  On
  Dask the scheduler reschedules the units of a lost worker itself; ``retries`` is passed to ``Client.submit``
  (so a unit that raised is also run again), and Dask's KilledWorker becomes `WorkerDied`.
* Memory: a unit's result goes to the parent (and the cache) as it finishes, so units return small results (an
  atlas cell: one row); each returns beside its result its worker's peak RSS (`UnitsReport.workers`).
* ``cache_dir``: every finished unit is stored there at once (pickle, atomically: temp file + rename), under
  its key.  A run that is killed (even SIGKILL) and started again loads the stored units and computes only the
  missing ones.  The caller deletes the folder when its run has succeeded (`clear_cache`).
* ``progress(UnitProgress)`` is called after every finished unit (done / total, elapsed, ETA, last label).
* Ctrl-C: pending units are cancelled, local worker processes killed (cluster futures cancelled, the client
  closed) and KeyboardInterrupt re-raised; units already stored stay in the cache.  The workers ignore SIGINT
  (it is blocked while they are forked), so a Ctrl-C of the terminal reaches the parent only.
* An exception raised by a unit's function is re-raised here as `UnitError` (label and original exception);
  the other pending units are cancelled.

Results are returned in the order of the units, so anything assembled from them (CSV rows) is byte-identical
whichever executor ran them and in whatever order they finished.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache, cached_property
from pathlib import Path
from typing import Any

from tippe_bif.atomic import write_bytes_atomic

__all__ = [
    "ExecutionSettings",
    "Unit",
    "UnitError",
    "UnitProgress",
    "UnitsReport",
    "WorkerDied",
    "WorkerUsage",
    "clear_cache",
    "code_version",
    "default_workers",
    "run_units",
]


@cache
def code_version() -> str:
    """A hash of the package's version and every source file: stored results of other code are never reused."""
    from tippe_bif._version import __version__

    root = Path(__file__).resolve().parent
    digest = hashlib.sha256(__version__.encode())
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _qualified(fn: Callable[..., Any]) -> str:
    return f"{fn.__module__}:{fn.__qualname__}"


@dataclass(frozen=True)
class Unit:
    """One independent piece of work: ``fn(**kwargs)``, a pure function of JSON-like inputs (see the module doc)."""

    fn: Callable[..., Any]
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    label: str = ""

    @cached_property
    def key(self) -> str:
        text = json.dumps(
            {"fn": _qualified(self.fn), "kwargs": self.kwargs, "code": code_version()},
            sort_keys=True,
            allow_nan=True,
            default=_json_default,
        )
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    def run(self) -> Any:
        return self.fn(**self.kwargs)


def _json_default(value: Any) -> Any:
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return value.tolist()
    raise TypeError(f"a work unit's input must be JSON-like; got {type(value).__name__}")


class UnitError(RuntimeError):
    """A work unit raised; `label` names the unit and `original` is the exception."""

    def __init__(self, label: str, original: BaseException):
        super().__init__(f"{label}: {type(original).__name__}: {original}")
        self.label = label
        self.original = original


@dataclass(frozen=True)
class ExecutionSettings:
    """Where units run: workers=1 in-process, N local processes, None all cores; scheduler: a Dask cluster.
    retries: how many times a unit is run again after its worker died (Dask: also after it raised)."""

    workers: int | None = None
    scheduler: str | None = None
    retries: int = 1

    def describe(self) -> str:
        if self.scheduler:
            return f"Dask cluster at {self.scheduler}"
        n = self.resolved_workers()
        return "in-process (serial)" if n == 1 else f"{n} local processes"

    def resolved_workers(self) -> int:
        return max(1, self.workers if self.workers is not None else default_workers())


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class UnitProgress:
    done: int
    total: int
    from_cache: int
    elapsed: float
    label: str

    @property
    def eta(self) -> float | None:
        """Seconds left, from the pace of the units computed so far (None before the first one)."""
        computed = self.done - self.from_cache
        if computed <= 0 or self.done >= self.total:
            return None if self.done < self.total else 0.0
        return self.elapsed / computed * (self.total - self.done)


@dataclass(frozen=True)
class WorkerUsage:
    """One worker process ("host:pid"): the units it computed in this call and its peak resident memory (MB)."""

    worker: str
    units: int
    peak_rss_mb: float


@dataclass
class UnitsReport:
    """Results in the order of the units, the compute time of each (0 if loaded), and whether it was stored;
    the workers that computed them, and a line for each worker death that was survived (units run again)."""

    results: list[Any]
    seconds: list[float]
    from_cache: list[bool]
    elapsed: float
    executor: str
    distinct: int = 0  # units after merging equal keys
    computed: int = 0  # distinct units computed by this call (the others were loaded from the cache)
    workers: list[WorkerUsage] = field(default_factory=list)
    worker_deaths: list[str] = field(default_factory=list)


# ------------------------------------------------------------------------------------------------ the cache
def _cache_path(cache_dir: Path, key: str) -> Path:
    return cache_dir / f"{key}.pkl"


def _load(cache_dir: Path | None, key: str) -> tuple[bool, Any, float]:
    if cache_dir is None:
        return False, None, 0.0
    try:
        with open(_cache_path(cache_dir, key), "rb") as fh:
            stored = pickle.load(fh)
        return True, stored["result"], float(stored["seconds"])
    except (OSError, EOFError, pickle.UnpicklingError, KeyError, TypeError):
        return False, None, 0.0  # missing or torn (cannot be: writes are atomic) -> compute again


def _store(cache_dir: Path | None, key: str, result: Any, seconds: float) -> None:
    if cache_dir is None:
        return
    data = pickle.dumps({"result": result, "seconds": seconds}, protocol=pickle.HIGHEST_PROTOCOL)
    write_bytes_atomic(_cache_path(cache_dir, key), data)  # a half-written temporary has _PARTIAL in its name


_PARTIAL = ".tmp-"  # the infix of a cache file being written (tippe_bif.atomic's temporaries)


def _unlink(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _sweep_partial(cache_dir: Path | None) -> None:
    """Remove cache files left half-written (a Ctrl-C can land between creating a temporary and the try that
    cleans it up): the cache then holds finished units only."""
    if cache_dir is not None:
        for path in cache_dir.glob(f".*{_PARTIAL}*"):
            _unlink(path)


def clear_cache(cache_dir: str | os.PathLike) -> None:
    """Delete a cache folder (after the run that used it has succeeded)."""
    import shutil

    shutil.rmtree(cache_dir, ignore_errors=True)


# ------------------------------------------------------------------------------------------------ executors
def _worker_name() -> str:
    import socket

    return f"{socket.gethostname()}:{os.getpid()}"


def _peak_rss_mb() -> float:
    """This process's peak resident memory so far, in MB (ru_maxrss is in KiB on Linux, bytes on macOS)."""
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024


def _claim(claims: str, key: str) -> None:
    """Note in <claims>/<pid> which unit this worker is running: if the worker dies, the parent reads it there."""
    path = os.path.join(claims, str(os.getpid()))
    try:
        with open(path + ".tmp", "w") as fh:
            fh.write(key)
        os.replace(path + ".tmp", path)  # atomic: the parent never reads half a key
    except OSError:  # (folder gone or full: a death is then blamed on every unit in flight, not this one alone)
        pass


def _execute(
    fn: Callable[..., Any], kwargs: Mapping[str, Any], key: str = "", claims: str | None = None
) -> tuple[Any, float, str, float]:
    """What a worker runs: the unit; its compute time, the worker's name and the worker's peak RSS (MB) so far."""
    if claims is not None:
        _claim(claims, key)
    t0 = time.perf_counter()
    result = fn(**kwargs)
    return result, time.perf_counter() - t0, _worker_name(), _peak_rss_mb()


def _check_interrupt() -> None:
    from tippe_bif.interrupt import check_interrupt

    check_interrupt()


def run_units(
    units: Sequence[Unit],
    settings: ExecutionSettings | None = None,
    *,
    cache_dir: str | os.PathLike | None = None,
    progress: Callable[[UnitProgress], None] | None = None,
    retries: int | None = None,
) -> UnitsReport:
    """Run the units (see the module docstring); results in the order of `units`.

    retries: how many times a unit whose worker died is run again (default: ``settings.retries``)."""
    settings = settings or ExecutionSettings()
    retries = settings.retries if retries is None else retries
    if retries < 0:
        raise ValueError(f"retries must be an integer >= 0; got {retries!r}")
    folder = Path(cache_dir) if cache_dir is not None else None
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    keys = [u.key for u in units]
    first: dict[str, int] = {}
    for i, k in enumerate(keys):
        first.setdefault(k, i)
    distinct = [units[i] for i in first.values()]
    results: dict[str, Any] = {}
    seconds: dict[str, float] = {}
    cached: set[str] = set()
    pending: list[tuple[str, Unit]] = []
    for unit, key in zip(distinct, first):
        hit, value, dt = _load(folder, key)
        if hit:
            results[key], seconds[key] = value, dt
            cached.add(key)
        else:
            pending.append((key, unit))
    total = len(distinct)
    workers: dict[str, WorkerUsage] = {}

    def finished(key: str, unit: Unit, value: Any, dt: float, worker: str, rss_mb: float) -> None:
        _store(folder, key, value, dt)
        results[key], seconds[key] = value, dt
        seen = workers.get(worker)
        workers[worker] = WorkerUsage(
            worker, (seen.units if seen else 0) + 1, max(rss_mb, seen.peak_rss_mb if seen else 0.0)
        )
        if progress is not None:
            progress(UnitProgress(len(results), total, len(cached), time.perf_counter() - t0, unit.label))

    if progress is not None and cached:
        progress(UnitProgress(len(results), total, len(cached), 0.0, "stored results"))
    executor = settings.describe()
    deaths: list[str] = []
    try:
        if settings.scheduler:
            _run_dask(pending, settings.scheduler, finished, retries)
        elif settings.resolved_workers() == 1 or len(pending) <= 1:
            if len(pending) <= 1 and settings.resolved_workers() > 1:
                executor = "in-process (a single unit to compute)"
            _run_serial(pending, finished)
        else:
            n = min(settings.resolved_workers(), len(pending))
            deaths = _run_processes(pending, n, finished, retries, folder)
    except BaseException:
        _sweep_partial(folder)
        raise
    return UnitsReport(
        [results[k] for k in keys],
        [seconds[k] if first[k] == i else 0.0 for i, k in enumerate(keys)],
        [k in cached for k in keys],
        time.perf_counter() - t0,
        executor,
        total,
        total - len(cached),
        list(workers.values()),
        deaths,
    )


Finished = Callable[[str, Unit, Any, float, str, float], None]


def _label(unit: Unit) -> str:
    return unit.label or _qualified(unit.fn)


def _run_serial(pending: Sequence[tuple[str, Unit]], finished: Finished) -> None:
    for key, unit in pending:
        _check_interrupt()
        try:
            done = _execute(unit.fn, unit.kwargs)
        except (KeyboardInterrupt, UnitError):
            raise
        except Exception as exc:
            raise UnitError(_label(unit), exc) from exc
        finished(key, unit, *done)


# ------------------------------------------------------------------------------------------------ local processes
IDLE_SECONDS = 10.0  # an idle worker exits after this long; a study's second pool (its figures) reuses the first's


def _run_processes(
    pending: Sequence[tuple[str, Unit]], workers: int, finished: Finished, retries: int, cache_dir: Path | None
) -> list[str]:
    """Run the units on `workers` loky processes; a worker that dies costs its unit a retry.  Returns what died.

    The workers' notes go to a scratch folder inside the cache (if any: a run killed by SIGKILL leaves it there,
    and `clear_cache` takes it with the rest), else in the system's temporary folder."""
    import shutil

    claims = tempfile.mkdtemp(prefix=".claims-" if cache_dir else "tippe-bif-claims-", dir=cache_dir)
    died: dict[str, int] = {}  # key -> times a worker died while running it
    deaths: list[str] = []
    todo = list(pending)
    try:
        while todo:
            outcome = _run_on_pool(todo, workers, finished, claims)
            if outcome is None:
                return deaths
            cause, lost = outcome
            running = _claimed(claims, {key for key, _ in lost})
            # the units that were on a worker (none noted: it died between units; all of them pay)
            suspects = [(key, unit) for key, unit in lost if key in running] or lost
            for key, _ in suspects:
                died[key] = died.get(key, 0) + 1
            labels = [_label(unit) for _, unit in suspects]
            if any(died[key] > retries for key, _ in suspects):
                raise WorkerDied(cause, labels, retries)
            deaths.append(f"{WorkerDied(cause, labels, retries)}; run again")
            todo = lost
        return deaths
    finally:
        shutil.rmtree(claims, ignore_errors=True)


def _claimed(claims: str, keys: set[str]) -> set[str]:
    """The keys among `keys` that a worker noted as running (see `_claim`); the notes are then deleted (the
    workers of this pool are gone: the next pool's deaths are judged by its own notes)."""
    found = set()
    for path in Path(claims).iterdir():
        try:
            if not path.name.endswith(".tmp"):
                found.add(path.read_text())
            path.unlink()
        except OSError:
            pass
    return found & keys


def _run_on_pool(
    todo: Sequence[tuple[str, Unit]], workers: int, finished: Finished, claims: str
) -> tuple[str, list[tuple[str, Unit]]] | None:
    """Submit `todo` to the (reusable) loky pool and collect the results in submission order among the finished.

    None when every unit finished; (cause, the units left) when a worker died: loky then fails every pending
    future, stops the other workers and makes a fresh pool at the next call."""
    from multiprocessing import resource_tracker

    from loky import FIRST_COMPLETED, get_reusable_executor, wait
    from loky.process_executor import TerminatedWorkerError

    # the standard library's resource tracker unblocks SIGINT when it starts (in submit): start it beforehand
    resource_tracker.ensure_running()
    futures: dict[Any, tuple[str, Unit]] = {}
    with _DeferredSigint():  # workers are forked here and in submit: with SIGINT held back and blocked (see there)
        executor = get_reusable_executor(
            max_workers=workers,
            context=_mp_context(),
            timeout=IDLE_SECONDS,
            initializer=_worker_start,
            initargs=(os.getpid(),),
        )
    try:
        with _DeferredSigint():
            futures = {executor.submit(_execute, unit.fn, unit.kwargs, key, claims): (key, unit) for key, unit in todo}
        order = {fut: i for i, fut in enumerate(futures)}
        not_done = set(futures)
        lost: list[tuple[str, Unit]] = []
        cause = ""
        # A KeyboardInterrupt raised asynchronously inside `wait` or `result` can leave a future's lock held (it
        # lands between the lock's acquire and the `with` that would release it); loky's manager thread then hangs
        # on that lock when the pool is shut down.  So here a Ctrl-C only sets a mark, and the loop raises it
        # itself, between two waits (within 0.5 s).
        with _DeferredSigint(block=False) as sigint:
            while not_done and not sigint.caught:
                done, not_done = wait(not_done, timeout=0.5, return_when=FIRST_COMPLETED)
                _check_interrupt()
                for fut in sorted(done, key=order.__getitem__):  # deterministic cache writes
                    key, unit = futures[fut]
                    exc = fut.exception()
                    if exc is None:
                        finished(key, unit, *fut.result())
                    elif isinstance(exc, TerminatedWorkerError):
                        cause = cause or _exit_cause(exc)
                        lost.append((key, unit))
                    else:
                        raise UnitError(_label(unit), exc) from exc
        position = {key: i for i, (key, _) in enumerate(todo)}
        return (cause, sorted(lost, key=lambda item: position[item[0]])) if lost else None
    except BaseException:
        # a unit may run for minutes: kill, do not wait (loky fails the pending futures itself; cancelling them
        # first would make its manager thread trip over their state)
        executor.shutdown(wait=True, kill_workers=True)
        raise


def _mp_context() -> Any:
    """Linux: the forkserver, which imports the package once; each worker is forked from it with numpy and CasADi
    loaded (a fresh interpreter per worker costs an import each: 1.6x the start-up wall time on 2 busy cores).
    Elsewhere loky's own start method (a fresh interpreter)."""
    import multiprocessing as mp

    if not sys.platform.startswith("linux"):
        from loky.backend.context import get_context

        return get_context("loky")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["tippe_bif.study.products"])
    return ctx


def _exit_cause(exc: BaseException) -> str:
    """ "signal 9" / "exit status 3" from loky's report of a terminated worker (its exit codes, e.g. {SIGKILL(-9)})."""
    import re

    codes = [int(c) for c in re.findall(r"\((-?\d+)\)", str(exc))]
    if not codes:
        return "cause unknown"
    return ", ".join(f"signal {-c}" if c < 0 else f"exit status {c}" for c in codes)


class WorkerDied(RuntimeError):
    """A worker process died (killed by a signal, e.g. the OOM killer, or a crash) more often than retried."""

    def __init__(self, cause: str, labels: Sequence[str], retries: int):
        shown = ", ".join(labels[:10]) + (f" and {len(labels) - 10} more" if len(labels) > 10 else "")
        super().__init__(f"a worker died ({cause}) while running one of: {shown}")
        self.cause, self.labels, self.retries = cause, list(labels), retries


def _worker_start(parent: int) -> None:
    """Worker initializer: Ctrl-C is the parent's business (it cancels and kills the workers); the worker ends
    with the parent, even killed by SIGKILL (its OS parent may be another process: a death signal will not do)."""
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with, args=(parent,), name="tippe-bif: ends with the run", daemon=True).start()


def _exit_with(parent: int) -> None:
    """Block until process `parent` has ended, then end this process at once (a result would have no reader)."""
    import select

    try:
        handle = os.pidfd_open(parent)
    except ProcessLookupError:
        os._exit(1)
    except (AttributeError, OSError):  # pragma: no cover - no pidfd (not Linux >= 5.3): look once a second
        while _alive(parent):
            time.sleep(1.0)
        os._exit(1)
    select.select([handle], [], [])  # a pidfd becomes readable when its process ends
    os._exit(1)


def _alive(pid: int) -> bool:  # pragma: no cover - the fallback of _exit_with
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class _DeferredSigint:
    """Context: a SIGINT arriving inside is remembered and acted on (by the previous handler) on exit; inside,
    this thread blocks SIGINT, so that processes forked here start with it blocked (a Ctrl-C of the terminal,
    sent to every process of the group, then cannot print a traceback from a half-started worker).

    (Blocking alone is not enough for this process: the kernel then delivers the signal to another thread, e.g.
    a BLAS worker, and Python still raises KeyboardInterrupt in the main thread at once.)

    ``block=False``: only remember (no process is forked inside); the code inside polls ``caught`` and stops at a
    point of its choosing.
    """

    def __init__(self, block: bool = True) -> None:
        self.block = block

    def __enter__(self) -> _DeferredSigint:
        import signal
        import threading

        self.caught = False
        self.previous: Any = None
        self.mask: Any = None
        # (a program that ignores SIGINT keeps ignoring it: nothing to defer)
        if (
            threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is not signal.SIG_IGN
        ):
            self.previous = signal.signal(signal.SIGINT, self._remember)
            if self.block:
                self.mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        return self

    def _remember(self, signum: int, frame: Any) -> None:
        self.caught = True

    def __exit__(self, *exc: Any) -> None:
        import signal

        if self.previous is None:
            return
        if self.mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.mask)
        signal.signal(signal.SIGINT, self.previous)  # (runs a pending handler first: _remember)
        if self.caught and exc[0] is None:
            if callable(self.previous):
                self.previous(signal.SIGINT, None)  # the usual handler: raises KeyboardInterrupt
            raise KeyboardInterrupt


# ------------------------------------------------------------------------------------------------ Dask
def _run_dask(pending: Sequence[tuple[str, Unit]], address: str, finished: Finished, retries: int) -> None:
    try:
        from dask.distributed import Client, KilledWorker, as_completed
    except ImportError as exc:  # pragma: no cover - a dependency of the package
        raise RuntimeError(f"--scheduler needs dask.distributed: {exc}") from None
    client = Client(address, timeout="10s", set_as_default=False)
    futures = []
    try:
        # pure=False: never let Dask merge two units; the keys carry our hash for readable dashboards.  A unit whose
        # worker dies is rescheduled by Dask on another; retries also reruns a unit that raised (e.g. MemoryError)
        futures = [
            client.submit(_execute, unit.fn, unit.kwargs, key=f"tippe-{key}", pure=False, retries=retries)
            for key, unit in pending
        ]
        by_key = {fut.key: (key, unit) for fut, (key, unit) in zip(futures, pending)}
        for fut in as_completed(futures, loop=client.loop):
            _check_interrupt()
            key, unit = by_key[fut.key]
            try:
                done = fut.result()
            except KilledWorker as exc:  # the scheduler gave up: its workers died on this unit again and again
                raise WorkerDied(f"Dask: {type(exc).__name__}", [_label(unit)], retries) from exc
            except Exception as exc:
                raise UnitError(_label(unit), exc) from exc
            finished(key, unit, *done)
    except BaseException:
        if futures:
            client.cancel(futures)
        raise
    finally:
        client.close()
