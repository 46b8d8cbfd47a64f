"""The outcome map's files do not depend on how its cells were run, and a killed run resumes where it stopped."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from tippe_bif.atlas import run_study

STUDY = textwrap.dedent(
    """
    name: ci_atlas
    models: [viscous, dry]
    top: {eps: 0.3}
    outcome_map:
      x: {name: lam, min: 0.9, max: 1.1, n: 2}
      y: {name: spin, min: 3.0, max: 7.0, n: 2}
      tilt: 0.05
      t_max: 25.0
    """
)


@pytest.fixture
def study_file(tmp_path):
    p = tmp_path / "ci_atlas.yaml"
    p.write_text(STUDY)
    return p


def _csv(folder):
    return (folder / "outcome_map.csv").read_bytes()


@pytest.mark.slow
def test_map_is_byte_identical_in_process_on_two_processes_and_on_a_dask_cluster(study_file, tmp_path):
    serial = run_study(study_file, out=tmp_path / "serial", workers=1, figures=False, quiet=True)
    procs = run_study(study_file, out=tmp_path / "procs", workers=2, figures=False, quiet=True)
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask = run_study(
            study_file, out=tmp_path / "dask", scheduler=cluster.scheduler_address, figures=False, quiet=True
        )
    assert _csv(serial) == _csv(procs) == _csv(dask)
    lines = _csv(serial).decode().splitlines()
    assert len(lines) == 1 + 8
    assert lines[0].split(",")[:8] == ["model", "lam", "spin", "tilt", "eps", "alpha", "delta", "final"]


@pytest.mark.slow
def test_a_run_killed_half_way_resumes_and_recomputes_only_the_missing_cells(study_file, tmp_path):
    ref = run_study(study_file, out=tmp_path / "ref", workers=1, figures=False, quiet=True)
    out = tmp_path / "killed"
    cells = out / "ci_atlas" / ".cells"
    code = f"from tippe_bif.atlas import run_study; run_study({str(study_file)!r}, out={str(out)!r}, workers=1, figures=False, quiet=True)"
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not cells.exists() or len(list(cells.glob("*.json"))) < 3):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    stored = sorted(p.name for p in cells.glob("*.json"))
    assert 3 <= len(stored) < 8, stored
    assert not (out / "ci_atlas" / "outcome_map.csv").exists()
    mtimes = {p.name: p.stat().st_mtime_ns for p in cells.glob("*.json")}
    run_study(study_file, out=out, workers=1, figures=False, quiet=True)
    assert _csv(out / "ci_atlas") == _csv(ref)
    assert {p.name: p.stat().st_mtime_ns for p in cells.glob("*.json") if p.name in mtimes} == mtimes  # not redone
    import json

    assert json.loads((out / "ci_atlas" / "run.json").read_text())["computed_now"] == 8 - len(stored)


def test_bad_map_axis_is_a_one_line_error_with_exit_2(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(STUDY.replace("name: lam", "name: lambda"))
    r = subprocess.run(
        [sys.executable, "-m", "tippe_bif.atlas", str(p), "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "outcome_map.x.name" in r.stderr and "Traceback" not in r.stderr
