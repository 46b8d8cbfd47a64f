"""The execution layer: same results in the same order whatever runs the units, a cache that makes a killed run
resume, Ctrl-C that stops the workers, and a study run byte-identical on 1 and 2 processes and on a Dask cluster.
Robustness, from outside: SIGKILL of the run leaves no process of it alive; a worker process that dies (SIGKILL,
SIGSEGV) is named with its signal and its units run again, with the files of an undisturbed run; a `dask worker`
killed mid-run changes nothing in the results.
"""

from __future__ import annotations

import json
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
from tippe_bif.execution import ExecutionSettings, Unit, UnitError, WorkerDied, code_version, run_units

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


def _start(tmp_path, *, n, delay, workers, new_session=False):
    marks, cache = tmp_path / "marks", tmp_path / "cache"
    marks.mkdir(exist_ok=True)
    script = RUNNER.format(tests=str(TESTS), delay=delay, marks=str(marks), n=n, workers=workers, cache=str(cache))
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stderr=subprocess.PIPE, text=True, start_new_session=new_session
    )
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
@pytest.mark.parametrize("to_group", [False, True])
def test_ctrl_c_stops_the_workers_promptly(tmp_path, to_group):
    """SIGINT to the run, or (as a terminal's Ctrl-C does) to its whole process group, workers included."""
    proc, marks, _ = _start(tmp_path, n=6, delay=120.0, workers=2, new_session=to_group)
    _wait_for(lambda: len(list(marks.glob("*.pid"))) >= 2)  # both workers are inside a 2-minute unit
    pids = [int(p.read_text()) for p in marks.glob("*.pid")]
    t0 = time.monotonic()
    if to_group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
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


# ------------------------------------------------------------------------------------------------ robustness
def _descendants_alive(procs) -> list[int]:
    import psutil

    alive = []
    for p in procs:
        try:
            if p.status() != psutil.STATUS_ZOMBIE:
                alive.append(p.pid)
        except psutil.NoSuchProcess:
            pass
    return alive


@pytest.mark.slow
def test_sigkill_of_the_run_leaves_no_process_behind(tmp_path):
    import psutil

    proc, marks, _ = _start(tmp_path, n=6, delay=120.0, workers=2)
    try:
        _wait_for(lambda: len(list(marks.glob("*.pid"))) >= 2)  # both workers are inside a 2-minute unit
        started = psutil.Process(proc.pid).children(recursive=True)  # workers, resource trackers
        workers = {int(p.read_text()) for p in marks.glob("*.pid")}
        assert workers <= {p.pid for p in started}
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    t_end = time.monotonic() + 10.0
    while _descendants_alive(started) and time.monotonic() < t_end:
        time.sleep(0.05)
    assert _descendants_alive(started) == [], "processes of the killed run still alive 10 s later"


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGSEGV])
def test_a_worker_that_dies_is_named_with_its_signal_and_its_unit_run_again(tmp_path, signum):
    marker = tmp_path / "died"
    xs = [0.5 * k for k in range(6)]

    def units():
        killer = Unit(eu.dies_once, {"x": 7.0, "marker": str(marker), "signum": int(signum)}, label="the killer")
        return _units(xs[:3]) + [killer] + _units(xs[3:])

    report = run_units(units(), ExecutionSettings(workers=2), cache_dir=tmp_path / "cache")
    assert report.results == [x**2 for x in xs[:3]] + [49.0] + [x**2 for x in xs[3:]]
    assert marker.exists() and len(report.worker_deaths) == 1
    assert report.worker_deaths[0].startswith(f"a worker died (signal {int(signum)}) while running one of: ")
    assert "the killer" in report.worker_deaths[0]
    assert len(list((tmp_path / "cache").glob("*.pkl"))) == 7
    # without retries the run stops, naming the unit
    marker.unlink()
    with pytest.raises(WorkerDied, match=rf"a worker died \(signal {int(signum)}\) while running one of: .*the killer"):
        run_units(units(), ExecutionSettings(workers=2, retries=0))
    # a unit that always kills its worker fails after its retries; the others were computed
    doomed = _units([1.0, 2.0]) + [Unit(eu.always_dies, {"x": 3.0}, label="doomed")]
    with pytest.raises(WorkerDied, match="doomed") as info:
        run_units(doomed, ExecutionSettings(workers=2), cache_dir=tmp_path / "cache2", retries=2)
    assert info.value.retries == 2


@pytest.mark.slow
def test_a_study_whose_worker_dies_writes_the_files_of_an_undisturbed_run(tmp_path):
    """The mini study plus a task whose unit kills its worker process the first time (in flight with the real
    units): the retried run's tables and products equal those of a run where nothing died."""
    from tippe_bif.study import TASKS, Product, TaskOutput, load_study_text, run_study

    marker = tmp_path / "died"

    def killer_units(study, model, lam):
        return [Unit(eu.dies_once, {"x": lam, "marker": str(marker)}, label=f"killer {model}")]

    def killer_task(study, model, lam, results):
        """TEST DOUBLE: a product whose one unit takes its worker down the first time it runs."""
        return TaskOutput({"equilibria": [{"sq": results[killer_units(study, model, lam)[0]]}]})

    tasks = {**TASKS, "equilibria": Product("equilibria", "model_lambda", killer_task, killer_units)}
    study = load_study_text(MINI_STUDY.replace("comparison]", "comparison, equilibria]"), "mini.yaml")
    marker.write_text("already died")  # the undisturbed run
    run_study(study, out_dir=tmp_path / "calm", tasks=tasks, execution=ExecutionSettings(workers=2))
    marker.unlink()
    run_study(study, out_dir=tmp_path / "hit", tasks=tasks, execution=ExecutionSettings(workers=2))
    record = json.loads((tmp_path / "hit" / "mini" / "timings.json").read_text())["execution"]
    assert [d.split(" while")[0] for d in record["worker_deaths"]] == ["a worker died (signal 9)"]
    assert record["retries"] == 1 and record["workers"] and all(w["peak_rss_mb"] > 10 for w in record["workers"])
    assert "a worker died (signal 9) while running one of: " in (tmp_path / "hit" / "mini" / "run.log").read_text()
    calm = _data_files(tmp_path / "calm" / "mini")
    assert "equilibria.csv" in calm and any(k.endswith(".npz") for k in calm)
    assert _data_files(tmp_path / "hit" / "mini") == calm


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_dask_worker_killed_mid_run_changes_nothing(tmp_path):
    """`dask scheduler` + 2 `dask worker` processes on 127.0.0.1; one worker is SIGKILLed while it runs a unit:
    the scheduler moves its units to the other and the results are those of a serial run."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS.parent / "src"), str(TESTS)]))
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    scheduler = [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port)]
    worker = [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1", "--no-nanny"]
    procs = [subprocess.Popen([*scheduler, "--dashboard-address", ":0"], **quiet)]
    marks = tmp_path / "marks"
    marks.mkdir()
    xs = [float(k) for k in range(8)]
    units = [Unit(eu.slow_power, {"x": x, "delay": 1.0, "marks": str(marks)}, label=f"x={x}") for x in xs]
    try:
        procs += [subprocess.Popen([*worker, "--no-dashboard"], **quiet) for _ in range(2)]
        workers = {p.pid for p in procs[1:]}
        killed: list[tuple[int, Path]] = []

        def busy() -> list[tuple[int, Path]]:
            return [(int(p.read_text()), p) for p in marks.glob("*.pid") if int(p.read_text() or 0) in workers]

        def kill_one_busy_worker():
            _wait_for(busy, timeout=120)
            victim, mark = busy()[0]
            os.kill(victim, signal.SIGKILL)
            killed.append((victim, mark))

        import threading

        killer = threading.Thread(target=kill_one_busy_worker)
        killer.start()
        report = run_units(units, ExecutionSettings(scheduler=address))
        killer.join()
        assert report.results == [x**2 for x in xs]
        victim, mark = killed[0]
        assert next(p for p in procs if p.pid == victim).wait(timeout=10) == -signal.SIGKILL
        assert int(mark.read_text()) in workers - {victim}  # its unit was run again, on the other worker
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait(timeout=30)


def test_study_files_set_retries_within_range():
    from tippe_bif.study import StudyError, load_study_text
    from tippe_bif.study.runner import study_execution

    text = "name: r\nmodels: [viscous]\nlambdas: [1.0]\ncompute: [equilibria]\n"
    assert study_execution(load_study_text(text, "r.yaml")).retries == 1
    assert study_execution(load_study_text(text + "execution: {retries: 3}\n", "r.yaml")).retries == 3
    with pytest.raises(StudyError, match=r"execution\.retries: must be an integer >= 0"):
        load_study_text(text + "execution: {retries: -1}\n", "r.yaml")
    with pytest.raises(ValueError, match="retries must be an integer >= 0"):
        run_units(_units([1.0]), retries=-1)
