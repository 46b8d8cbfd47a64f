"""Shared helpers for the study/CLI tests (imported by test_study_*.py and test_cli_*.py), and their own check."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
STUDIES = REPO / "studies"

FULL_STUDY = """\
name: full-example
description: every key of the format
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous, dry, contensou]
lambdas: [0.6, 0.9, 1.1, 1.5]
lambda_range: {min: 0.6, max: 1.5, points: 10}
window: {W_min: -3, W_max: 3, theta_min: 0.05, theta_max: 3.0}
compute:
  phase_portraits: true
  equilibria: true
  nutation_boundaries: true
  lambda_continuation: true
  stability_chart: true
  comparison: true
  validation: false
lambda_continuation: {jellett_L: [0.5, 1.0]}
numerics: {grid: [41, 31], ds: 0.01, ds_min: 1.0e-5, ds_max: 0.05, max_points: 2000, amplitude: paper}
output: {folder: results, formats: [png, pdf], dpi: 150}
"""


def run_cli(*args, cwd=None):
    env = dict(os.environ)
    env.pop("PYTHONWARNINGS", None)
    return subprocess.run(
        [sys.executable, "-m", "tippe_bif.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=120,
    )


def snapshot(folder: Path) -> dict[str, bytes]:
    """relative path -> bytes of every file below folder (hidden ones included)."""
    folder = Path(folder)
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_snapshot_sees_hidden_and_nested_files(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / ".hidden").write_bytes(b"x")
    (tmp_path / "top.csv").write_text("a\n")
    assert snapshot(tmp_path) == {"d/.hidden": b"x", "top.csv": b"a\n"}
    assert snapshot(tmp_path / "missing") == {}
