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
* `ExecutionSettings`: ``workers=1`` runs in this process (serial), ``workers=N`` on N local processes
  (``concurrent.futures.ProcessPoolExecutor``, 'forkserver' start method on Linux, else 'spawn'), ``workers=None``
  on all cores; ``scheduler="tcp://host:8786"`` sends the units to an existing Dask distributed cluster
  (``dask scheduler`` / ``dask worker``) through ``dask.distributed.Client``.
* ``cache_dir``: every finished unit is stored there at once (pickle, atomically: temp file + rename), under
  its key.  A run that is killed (even SIGKILL) and started again loads the stored units and computes only the
  missing ones.  The caller deletes the folder when its run has succeeded (`clear_cache`).
* ``progress(UnitProgress)`` is called after every finished unit (done / total, elapsed, ETA, last label).
* Ctrl-C: pending units are cancelled, local worker processes terminated (cluster futures cancelled, the client
  closed) and KeyboardInterrupt re-raised; units already stored stay in the cache.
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

__all__ = [
    "ExecutionSettings",
    "Unit",
    "UnitError",
    "UnitProgress",
    "UnitsReport",
    "clear_cache",
    "code_version",
    "default_workers",
    "run_units",
]


@cache
def code_version() -> str:
    """A hash of the package's version and every source file: stored results of other code are never reused."""
    from tippe_bif import __version__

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
    """Where units run: workers=1 in-process, N local processes, None all cores; scheduler: a Dask cluster."""

    workers: int | None = None
    scheduler: str | None = None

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


@dataclass
class UnitsReport:
    """Results in the order of the units, the compute time of each (0 if loaded), and whether it was stored."""

    results: list[Any]
    seconds: list[float]
    from_cache: list[bool]
    elapsed: float
    executor: str
    distinct: int = 0  # units after merging equal keys
    computed: int = 0  # distinct units computed by this call (the others were loaded from the cache)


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
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{key}{_PARTIAL}", dir=cache_dir)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, _cache_path(cache_dir, key))
    except BaseException:
        if tmp is not None:
            _unlink(Path(tmp))
        raise


_PARTIAL = ".tmp-"  # the infix of a cache file being written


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
def _execute(fn: Callable[..., Any], kwargs: Mapping[str, Any]) -> tuple[Any, float]:
    """What a worker runs: the unit and its compute time."""
    t0 = time.perf_counter()
    result = fn(**kwargs)
    return result, time.perf_counter() - t0


def _check_interrupt() -> None:
    from tippe_bif.interrupt import check_interrupt

    check_interrupt()


def run_units(
    units: Sequence[Unit],
    settings: ExecutionSettings | None = None,
    *,
    cache_dir: str | os.PathLike | None = None,
    progress: Callable[[UnitProgress], None] | None = None,
) -> UnitsReport:
    """Run the units (see the module docstring); results in the order of `units`."""
    settings = settings or ExecutionSettings()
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

    def finished(key: str, unit: Unit, value: Any, dt: float) -> None:
        _store(folder, key, value, dt)
        results[key], seconds[key] = value, dt
        if progress is not None:
            progress(UnitProgress(len(results), total, len(cached), time.perf_counter() - t0, unit.label))

    if progress is not None and cached:
        progress(UnitProgress(len(results), total, len(cached), 0.0, "stored results"))
    executor = settings.describe()
    try:
        if settings.scheduler:
            _run_dask(pending, settings.scheduler, finished)
        elif settings.resolved_workers() == 1 or len(pending) <= 1:
            if len(pending) <= 1 and settings.resolved_workers() > 1:
                executor = "in-process (a single unit to compute)"
            _run_serial(pending, finished)
        else:
            _run_processes(pending, min(settings.resolved_workers(), len(pending)), finished)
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
    )


Finished = Callable[[str, Unit, Any, float], None]


def _run_serial(pending: Sequence[tuple[str, Unit]], finished: Finished) -> None:
    for key, unit in pending:
        _check_interrupt()
        try:
            value, dt = _execute(unit.fn, unit.kwargs)
        except (KeyboardInterrupt, UnitError):
            raise
        except Exception as exc:
            raise UnitError(unit.label or _qualified(unit.fn), exc) from exc
        finished(key, unit, value, dt)


def _mp_context():
    import multiprocessing as mp

    method = "forkserver" if sys.platform.startswith("linux") else "spawn"
    ctx = mp.get_context(method)
    if method == "forkserver":
        # the server imports the package once; each worker is forked from it with numpy and CasADi loaded
        ctx.set_forkserver_preload(["tippe_bif.study.products"])
    return ctx


def _worker_start(ready: Any) -> None:
    """Worker initializer: Ctrl-C is the parent's business (it cancels and terminates the workers); say "ready"."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    ready.put(os.getpid())


def _noop() -> None:
    return None


def _wait_until_started(ready: Any, expected: int, warmups: list, timeout: float = 300.0) -> None:
    """Wait for every worker's "ready"; a worker that dies while starting breaks the pool: raise, never hang."""
    received, t_end = 0, time.monotonic() + timeout
    while received < expected:
        if not ready.empty():
            ready.get()
            received += 1
            continue
        for fut in warmups:
            if fut.done() and fut.exception() is not None:
                raise RuntimeError(f"a worker process could not start: {fut.exception()}")
        if time.monotonic() > t_end:
            raise RuntimeError(f"worker processes did not start within {timeout:.0f} s")
        time.sleep(0.01)
    for fut in warmups:
        fut.result()


def _run_processes(pending: Sequence[tuple[str, Unit]], workers: int, finished: Finished) -> None:
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = _mp_context()
    ready = ctx.SimpleQueue()
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_start, initargs=(ready,))
    futures: dict[Any, tuple[str, Unit]] = {}
    try:
        # A SIGINT while a worker is half-started would leave it orphaned (and printing a traceback): it is held
        # back until every worker has started (a second or two), then handled at once.
        with _DeferredSigint():
            warmups = [pool.submit(_noop) for _ in range(workers)]  # starts every worker now
            _wait_until_started(ready, len(getattr(pool, "_processes", None) or {}), warmups)
            futures = {pool.submit(_execute, unit.fn, unit.kwargs): (key, unit) for key, unit in pending}
        order = {key: i for i, (key, _) in enumerate(pending)}
        not_done = set(futures)
        while not_done:
            done, not_done = wait(not_done, timeout=0.5, return_when=FIRST_COMPLETED)
            _check_interrupt()
            # store in submission order among the finished ones: deterministic cache writes
            for fut in sorted(done, key=lambda f: order[futures[f][0]]):
                key, unit = futures[fut]
                try:
                    value, dt = fut.result()
                except Exception as exc:
                    raise UnitError(unit.label or _qualified(unit.fn), exc) from exc
                finished(key, unit, value, dt)
    except BaseException:
        for fut in futures:
            fut.cancel()
        _terminate(pool)
        raise
    pool.shutdown(wait=True)


class _DeferredSigint:
    """Context: a SIGINT arriving inside is remembered and acted on (by the previous handler) on exit.

    (Blocking the signal with pthread_sigmask is not enough: the kernel then delivers it to another thread,
    e.g. a BLAS worker, and Python still raises KeyboardInterrupt in the main thread at once.)
    """

    def __enter__(self) -> _DeferredSigint:
        import signal
        import threading

        self.caught = False
        self.previous: Any = None
        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGINT, self._remember)
        return self

    def _remember(self, signum: int, frame: Any) -> None:
        self.caught = True

    def __exit__(self, *exc: Any) -> None:
        import signal

        if self.previous is None:
            return
        signal.signal(signal.SIGINT, self.previous)
        if self.caught and exc[0] is None:
            if callable(self.previous):
                self.previous(signal.SIGINT, None)  # the usual handler: raises KeyboardInterrupt
            raise KeyboardInterrupt


def _terminate(pool: Any) -> None:
    """Stop the workers now (a unit may run for minutes; shutdown alone would wait for it)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # no public handle on them
    pool.shutdown(wait=False, cancel_futures=True)  # (this forgets the processes: take them first)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    for proc in processes:
        proc.join(timeout=5)


def _run_dask(pending: Sequence[tuple[str, Unit]], address: str, finished: Finished) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - a dependency of the package
        raise RuntimeError(f"--scheduler needs dask.distributed: {exc}") from None
    client = Client(address, timeout="10s", set_as_default=False)
    futures = []
    try:
        # pure=False: never let Dask merge two units; the keys carry our hash for readable dashboards
        futures = [
            client.submit(_execute, unit.fn, unit.kwargs, key=f"tippe-{key}", pure=False) for key, unit in pending
        ]
        by_key = {fut.key: (key, unit) for fut, (key, unit) in zip(futures, pending)}
        for fut in as_completed(futures, loop=client.loop):
            _check_interrupt()
            key, unit = by_key[fut.key]
            try:
                value, dt = fut.result()
            except Exception as exc:
                raise UnitError(unit.label or _qualified(unit.fn), exc) from exc
            finished(key, unit, value, dt)
    except BaseException:
        if futures:
            client.cancel(futures)
        raise
    finally:
        client.close()
