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


ADAPTIVE = textwrap.dedent(
    """
    name: ci_adaptive
    models: [viscous]
    top: {eps: 0.3}
    compute: [outcome_map]
    outcome_map:
      x: {name: lam, min: 0.7, max: 1.3, n: 3}
      y: {name: spin, min: 1.0, max: 7.0, n: 2}
      tilt: 0.05
      t_max: 25.0
      refine: {levels: 2}
    output: {formats: [png]}
    """
)


def _adaptive(folder):
    return {
        name: (folder / "ci_adaptive" / name).read_bytes()
        for name in ("outcome_map.csv", "products/outcome_map/viscous.json", "products/outcome_map/viscous_fine.npz")
    }


@pytest.mark.slow
def test_adaptive_map_is_identical_in_process_on_two_processes_and_on_a_dask_cluster(tmp_path):
    import csv

    import numpy as np
    from dask.distributed import LocalCluster

    study = load_study_text(ADAPTIVE, "ci_adaptive.yaml")
    run_study(study, out_dir=tmp_path / "serial", execution=ExecutionSettings(workers=1))
    run_study(study, out_dir=tmp_path / "procs", execution=ExecutionSettings(workers=2))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        run_study(study, out_dir=tmp_path / "dask", execution=ExecutionSettings(scheduler=cluster.scheduler_address))
    serial = _adaptive(tmp_path / "serial")
    assert serial == _adaptive(tmp_path / "procs") == _adaptive(tmp_path / "dask")

    folder = tmp_path / "serial" / "ci_adaptive"
    rows = list(csv.DictReader((folder / "outcome_map.csv").open()))
    levels = {int(r["level"]) for r in rows}
    assert levels == {0, 1, 2}  # the map was refined down to the last level
    assert sum(r["level"] == "0" for r in rows) == 6  # the coarse grid
    product = json.loads((folder / "products" / "outcome_map" / "viscous.json").read_text())
    assert product["refine"]["computed"] == len(rows) < product["refine"]["fine_grid"] == 9 * 5
    # every computed cell sits on the fine lattice and its class is the fine grid's class there
    with np.load(folder / "products" / "outcome_map" / "viscous_fine.npz") as fine:
        classes, xs, ys = fine["classes"], fine["x"], fine["y"]
    assert classes.shape == (5, 9)
    finals = ["upright", "tilted", "inverted"]
    for r in rows:
        i, j = int(np.argmin(abs(xs - float(r["lam"])))), int(np.argmin(abs(ys - float(r["spin"]))))
        assert abs(xs[i] - float(r["lam"])) < 1e-12 and abs(ys[j] - float(r["spin"])) < 1e-12
        assert finals[classes[j, i]] == r["final"]
    notes = json.loads((folder / "run.json").read_text())["notes"]
    assert any(f"{len(rows)} cells computed of the 45" in n for n in notes)


@pytest.mark.slow
def test_a_killed_adaptive_run_resumes_from_its_stored_cells(tmp_path):
    study_file = tmp_path / "ci_adaptive.yaml"
    study_file.write_text(ADAPTIVE)
    ref = run_study(
        load_study_text(ADAPTIVE, "ci_adaptive.yaml"), out_dir=tmp_path / "ref", execution=ExecutionSettings(workers=1)
    )
    total = ref.units_computed
    out = tmp_path / "killed"
    cache = out / ".ci_adaptive.cache"
    cmd = [sys.executable, "-m", "tippe_bif", "run", str(study_file), "--workers", "1", "--quiet", "--out", str(out)]
    proc = subprocess.Popen(cmd, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not cache.exists() or len(list(cache.glob("*.pkl"))) < 8):
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    stored = len(list(cache.glob("*.pkl")))
    assert 8 <= stored < total  # killed inside the refinement (the coarse grid has 6 cells)
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert _adaptive(out) == _adaptive(tmp_path / "ref")
    record = json.loads((out / "ci_adaptive" / "timings.json").read_text())
    assert record["execution"]["units_from_cache"] == stored
    assert record["execution"]["units_computed"] == total - stored


def test_refine_needs_two_values_per_axis_and_a_level_in_range(tmp_path):
    p = tmp_path / "bad.yaml"
    for old, new, key in [
        ("levels: 2", "levels: 9", "outcome_map.refine.levels"),
        ("n: 3", "n: 1", "outcome_map.x.n"),
        ("levels: 2", "level: 2", "outcome_map.refine.level"),
    ]:
        p.write_text(ADAPTIVE.replace(old, new))
        r = subprocess.run([sys.executable, "-m", "tippe_bif", "validate", str(p)], capture_output=True, text=True)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and key in r.stderr, r.stderr
