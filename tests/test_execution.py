"""The execution layer: same results in the same order whatever runs the units, a cache that makes a killed run
resume, Ctrl-C that stops the workers, and a study run byte-identical on 1 and 2 processes and on a Dask cluster.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import execution_units as eu
from test_study_helpers import snapshot
from tippe_bif.execution import ExecutionSettings, Unit, UnitError, code_version, run_units

TESTS = Path(__file__).resolve().parent


def _units(xs, fn=eu.power):
    return [Unit(fn, {"x": x}, label=f"x={x}") for x in xs]


def test_serial_results_in_order_duplicates_computed_once(tmp_path):
    xs = [3.0, 1.5, 3.0, -2.0]
    events = []
    report = run_units(_units(xs), ExecutionSettings(workers=1), cache_dir=tmp_path, progress=events.append)
    assert report.results == [9.0, 2.25, 9.0, 4.0]
    assert report.computed == 3 and [e.done for e in events] == [1, 2, 3] and events[-1].total == 3
    assert report.from_cache == [False, False, False, False]
    assert len(list(tmp_path.glob("*.pkl"))) == 3  # one stored file per distinct unit, no temporaries


def test_key_depends_on_function_inputs_and_code():
    a, b = Unit(eu.power, {"x": 2.0}), Unit(eu.power, {"x": 2.0, "n": 3})
    assert a.key != b.key and a.key == Unit(eu.power, {"x": 2.0}, label="other label").key
    assert Unit(eu.slow_power, {"x": 2.0}).key != a.key
    assert len(code_version()) == 16


def test_a_failing_unit_is_named():
    with pytest.raises(UnitError, match=r"x=1.0: ArithmeticError: no result at x=1.0") as info:
        run_units(_units([1.0], eu.fails), ExecutionSettings(workers=1))
    assert isinstance(info.value.original, ArithmeticError)


def test_stored_units_are_not_recomputed(tmp_path):
    xs = [0.5 * k for k in range(6)]
    first = run_units(_units(xs), ExecutionSettings(workers=1), cache_dir=tmp_path)
    stored = sorted(tmp_path.glob("*.pkl"))
    for path in stored[:2]:
        path.unlink()
    again = run_units(_units(xs), ExecutionSettings(workers=1), cache_dir=tmp_path)
    assert again.results == first.results and again.computed == 2 and sum(again.from_cache) == 4


@pytest.mark.slow
def test_two_processes_give_the_serial_results_and_a_failure_stops_them(tmp_path):
    xs = [0.1 * k for k in range(8)]
    serial = run_units(_units(xs), ExecutionSettings(workers=1))
    parallel = run_units(_units(xs), ExecutionSettings(workers=2), cache_dir=tmp_path)
    assert parallel.results == serial.results and parallel.executor == "2 local processes"
    with pytest.raises(UnitError, match="ArithmeticError"):
        run_units(_units([1.0, 2.0], eu.fails), ExecutionSettings(workers=2))


RUNNER = textwrap.dedent(
    """\
    import sys
    sys.path.insert(0, {tests!r})
    import execution_units as eu
    from tippe_bif.execution import ExecutionSettings, Unit, run_units
    units = [Unit(eu.slow_power, {{"x": float(k), "delay": {delay}, "marks": {marks!r}}}) for k in range({n})]
    try:
        run_units(units, ExecutionSettings(workers={workers}), cache_dir={cache!r})
    except KeyboardInterrupt:
        sys.exit(130)
    """
)


def _start(tmp_path, *, n, delay, workers):
    marks, cache = tmp_path / "marks", tmp_path / "cache"
    marks.mkdir(exist_ok=True)
    script = RUNNER.format(tests=str(TESTS), delay=delay, marks=str(marks), n=n, workers=workers, cache=str(cache))
    proc = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    return proc, marks, cache


def _wait_for(predicate, timeout=60.0):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if predicate():
            return
        time.sleep(0.05)
    pytest.fail("timed out")


@pytest.mark.slow
def test_sigkill_then_restart_computes_only_the_missing_units(tmp_path):
    proc, marks, cache = _start(tmp_path, n=12, delay=0.15, workers=1)
    _wait_for(lambda: len(list(cache.glob("*.pkl"))) >= 4)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    stored = len(list(cache.glob("*.pkl")))
    assert 4 <= stored < 12  # (a temporary file of a write cut short may stay: it is never read)
    units = [Unit(eu.slow_power, {"x": float(k), "delay": 0.15, "marks": str(marks)}) for k in range(12)]
    report = run_units(units, ExecutionSettings(workers=1), cache_dir=cache)
    assert report.computed == 12 - stored and sum(report.from_cache) == stored
    assert report.results == [float(k) ** 2 for k in range(12)]


@pytest.mark.slow
def test_ctrl_c_stops_the_workers_promptly(tmp_path):
    proc, marks, _ = _start(tmp_path, n=6, delay=120.0, workers=2)
    _wait_for(lambda: len(list(marks.glob("*.pid"))) >= 2)  # both workers are inside a 2-minute unit
    pids = [int(p.read_text()) for p in marks.glob("*.pid")]
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        _out, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("SIGINT ignored")
    assert proc.returncode == 130, err
    assert time.monotonic() - t0 < 5.0
    assert "Traceback" not in err
    for pid in pids:  # the workers are gone, not left computing
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


MINI_STUDY = """\
name: mini
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous, contensou]
lambdas: [1.1]
compute: [phase_portraits, comparison]
numerics: {grid: [17, 15]}
output: {formats: [png], dpi: 30}
"""


def _data_files(folder: Path) -> dict[str, bytes]:
    """CSVs and stored products (figures, run.json and run.log hold timings or renderer bytes)."""
    return {k: v for k, v in snapshot(folder).items() if k.endswith(".csv") or k.startswith("products/")}


@pytest.mark.slow
def test_study_is_byte_identical_in_process_on_two_processes_and_on_a_dask_cluster(tmp_path):
    from dask.distributed import LocalCluster

    from tippe_bif.study import load_study_text, run_study

    study = load_study_text(MINI_STUDY, "mini.yaml")
    run_study(study, out_dir=tmp_path / "w1", execution=ExecutionSettings(workers=1))
    run_study(study, out_dir=tmp_path / "w2", execution=ExecutionSettings(workers=2))
    serial = _data_files(tmp_path / "w1" / "mini")
    assert any(k.endswith(".npz") for k in serial) and "comparison.csv" in serial
    assert _data_files(tmp_path / "w2" / "mini") == serial
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = run_study(
            study, out_dir=tmp_path / "dask", execution=ExecutionSettings(scheduler=cluster.scheduler_address)
        )
    assert result.executor.startswith("Dask cluster at")
    assert _data_files(tmp_path / "dask" / "mini") == serial
