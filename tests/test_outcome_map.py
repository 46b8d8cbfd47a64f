"""The outcome map through the study runner: the files do not depend on how its cells ran, a killed run resumes."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from tippe_bif.execution import ExecutionSettings
from tippe_bif.study import load_study_text, run_study

STUDY = textwrap.dedent(
    """
    name: ci_atlas
    models: [viscous, dry]
    top: {eps: 0.3}
    compute: [outcome_map]
    outcome_map:
      x: {name: lam, min: 0.9, max: 1.1, n: 2}
      y: {name: spin, min: 3.0, max: 7.0, n: 2}
      tilt: 0.05
      t_max: 25.0
    output: {formats: [png]}
    """
)
N_CELLS = 8


def _csv(folder):
    return (folder / "ci_atlas" / "outcome_map.csv").read_bytes()


@pytest.mark.slow
def test_map_is_byte_identical_in_process_on_two_processes_and_on_a_dask_cluster(tmp_path):
    from dask.distributed import LocalCluster

    study = load_study_text(STUDY, "ci_atlas.yaml")
    run_study(study, out_dir=tmp_path / "serial", execution=ExecutionSettings(workers=1))
    run_study(study, out_dir=tmp_path / "procs", execution=ExecutionSettings(workers=2))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = run_study(
            study, out_dir=tmp_path / "dask", execution=ExecutionSettings(scheduler=cluster.scheduler_address)
        )
    assert result.executor.startswith("Dask cluster at")
    serial = _csv(tmp_path / "serial")
    assert serial == _csv(tmp_path / "procs") == _csv(tmp_path / "dask")
    lines = serial.decode().splitlines()
    assert len(lines) == 1 + N_CELLS
    assert lines[0].split(",")[:8] == ["model", "lam", "spin", "tilt", "eps", "alpha", "delta", "final"]
    notes = json.loads((tmp_path / "serial" / "ci_atlas" / "run.json").read_text())["notes"]
    assert any("sliding theory agrees" in n for n in notes)


@pytest.mark.slow
def test_a_run_killed_half_way_resumes_and_recomputes_only_the_missing_cells(tmp_path):
    study_file = tmp_path / "ci_atlas.yaml"
    study_file.write_text(STUDY)
    run_study(load_study_text(STUDY, "ci_atlas.yaml"), out_dir=tmp_path / "ref", execution=ExecutionSettings(workers=1))
    out = tmp_path / "killed"
    cache = out / ".ci_atlas.cache"
    cmd = [sys.executable, "-m", "tippe_bif", "run", str(study_file), "--workers", "1", "--quiet", "--out", str(out)]
    proc = subprocess.Popen(cmd, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not cache.exists() or len(list(cache.glob("*.pkl"))) < 3):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    stored = {p.name: p.stat().st_mtime_ns for p in cache.glob("*.pkl")}
    assert 3 <= len(stored) < N_CELLS, stored
    assert not (out / "ci_atlas" / "outcome_map.csv").exists()
    r = subprocess.run(cmd[:-2] + ["--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert _csv(out) == _csv(tmp_path / "ref")
    record = json.loads((out / "ci_atlas" / "timings.json").read_text())
    assert record["execution"]["units_from_cache"] == len(stored)


def test_bad_map_axis_is_a_one_line_error_with_exit_2(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(STUDY.replace("name: lam", "name: lambda"))
    r = subprocess.run([sys.executable, "-m", "tippe_bif", "validate", str(p)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "outcome_map.x.name" in r.stderr and "Traceback" not in r.stderr
    p.write_text(STUDY.replace("y: {name: spin, min: 3.0, max: 7.0, n: 2}", "y: {name: lam, min: 0.9, max: 1.0, n: 2}"))
    r = subprocess.run([sys.executable, "-m", "tippe_bif", "validate", str(p)], capture_output=True, text=True)
    assert r.returncode == 2 and "outcome_map.y.name" in r.stderr and r.stderr.count("\n") == 1
    p.write_text(STUDY.replace("min: 0.9, max: 1.1", "min: 0.9, max: 2.5"))
    r = subprocess.run([sys.executable, "-m", "tippe_bif", "validate", str(p)], capture_output=True, text=True)
    assert r.returncode == 2 and "outcome_map.x.max" in r.stderr and "(0, 2]" in r.stderr
