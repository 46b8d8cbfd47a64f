"""The friction_models product end to end on a tiny study: its tables, and its figures redrawn from the stored
products alone (the physics is switched off while rendering)."""

from __future__ import annotations

import csv

import pytest

from tippe_bif.execution import ExecutionSettings
from tippe_bif.study import load_study_text, render_study, run_study

TINY = """\
name: tiny_friction
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [contensou]
lambdas: [1.1]
compute: [friction_models]
numerics: {grid: [25, 19]}
output: {formats: [png], dpi: 40}
"""


def _boom(*args, **kwargs):
    raise AssertionError("the physics was called while rendering")


@pytest.mark.slow
def test_friction_models_tables_and_figures_from_stored_products(tmp_path, monkeypatch):
    study = load_study_text(TINY, "tiny_friction.yaml")
    run_study(study, out_dir=tmp_path, execution=ExecutionSettings(workers=1))
    folder = tmp_path / "tiny_friction"
    with (folder / "friction_models.csv").open(newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert float(row["lam"]) == 1.1 and 0.5 < float(row["drift_ratio_min"]) <= 1.0
    assert row["inverts_pade"] == row["inverts_exact"] == "true"
    with (folder / "friction_spin_decay.csv").open(newline="") as fh:
        decay = [r for r in csv.DictReader(fh) if float(r["c"]) == 0]
    # the zero-amplitude spin decay is the same for both laws (both have m(0) = 3 pi/16)
    assert decay and all(abs(float(r["L_rate_exact"]) - float(r["L_rate_pade"])) < 1e-12 for r in decay)
    figures = {p.name: p.read_bytes() for p in (folder / "figures").iterdir()}
    assert set(figures) == {
        f"friction_{n}.png" for n in ("law_comparison", "drift_comparison", "boundary_shift", "spin_decay")
    }
    import tippe_bif.analysis.friction_comparison as fc
    import tippe_bif.model.averaged as averaged

    for module, names in ((averaged, ("evaluate_field",)), (fc, ("drift_comparison", "boundary_shift"))):
        for name in names:
            monkeypatch.setattr(module, name, _boom)
    render_study(study, out_dir=tmp_path)
    assert {p.name: p.read_bytes() for p in (folder / "figures").iterdir()} == figures
