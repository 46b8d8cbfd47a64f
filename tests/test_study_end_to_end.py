"""The shipped smoke study end to end through the command line (real physics), and the task helpers.

The smoke study (dry friction, lambda = 0.9, 21 x 21 grid) takes a few seconds per run.
"""

from __future__ import annotations

import csv
import importlib
import json
import math
import re
import shutil
from dataclasses import dataclass, field

import numpy as np
import pytest

from test_study_helpers import STUDIES, run_cli, snapshot
from tippe_bif.curve_tables import curve_rows
from tippe_bif.study import Results, load_study
from tippe_bif.study import products as study_tasks
from tippe_bif.study.runner import plan_tasks

AUTO_LABEL = re.compile(r"^(EP|LP|BP|HB|UZ)(-(BP|LP|HB))?$")
EXPECTED = [
    "equilibria.csv",
    "equilibria_branches.csv",
    "equilibria_special_points.csv",
    "index.html",  # the explorer page: smoke.yaml has html among its formats
    "phase_portraits.csv",
    "phase_portraits_branches.csv",
    "phase_portraits_special_points.csv",
    "products/figures.json",
    "products/portraits/dry_lam0.9.json",
    "products/portraits/dry_lam0.9.npz",
    "run.json",
    "run.log",
    "timings.json",
    "figures/phase_portrait_dry_lam0.9.png",
]


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """Two runs of studies/smoke.yaml through the CLI, into two output roots."""
    base = tmp_path_factory.mktemp("smoke")
    shutil.copy(STUDIES / "smoke.yaml", base / "smoke.yaml")
    procs = [run_cli("run", "smoke.yaml", "--out", out, cwd=base) for out in ("a", "b")]
    return base, procs


def test_smoke_study_runs_and_writes_the_expected_files(smoke_runs):
    base, procs = smoke_runs
    for proc in procs:
        assert proc.returncode == 0, proc.stderr
        # one line per task with its time (stderr is not a terminal: no progress bar)
        assert "[1/2] phase_portraits (dry, lam=0.9) done in" in proc.stderr and "\x1b" not in proc.stderr
        assert proc.stdout.startswith("tippe-bif: wrote a/smoke") or proc.stdout.startswith("tippe-bif: wrote b/smoke")
    out = base / "a" / "smoke"
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert files == sorted(EXPECTED)
    assert (out / "figures" / "phase_portrait_dry_lam0.9.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    record = json.loads((out / "run.json").read_text())
    assert record["study"]["name"] == "smoke" and sorted(record["files"]) == sorted(EXPECTED)
    assert isinstance(record["notes"], list)


def test_smoke_csvs_are_finite_tidy_and_labelled(smoke_runs):
    base, _ = smoke_runs
    out = base / "a" / "smoke"
    for path in out.glob("*.csv"):
        text = path.read_text()
        assert not re.search(r"(^|,)(nan|inf|-inf)(,|$)", text, re.M), f"non-finite cell in {path.name}"
    points = _rows(out / "phase_portraits.csv")
    assert points and list(points[0])[:14] == [
        "model",
        "lam",
        "alpha",
        "mu",
        "rho",
        "eps",
        "amplitude",
        "kind",
        "branch",
        "point",
        "W",
        "theta",
        "stable",
        "label",
    ]
    assert {r["kind"] for r in points} == {"equilibrium", "nutation_boundary"}
    assert all(math.isfinite(float(r["W"])) and math.isfinite(float(r["theta"])) for r in points)
    assert all(r["label"] == "" or AUTO_LABEL.match(r["label"]) for r in points)
    specials = _rows(out / "phase_portraits_special_points.csv")
    assert specials and all(AUTO_LABEL.match(r["label"]) for r in specials)
    # every special point sits on its branch, at the point index it names
    by_key = {(r["kind"], r["branch"], r["point"]): r for r in points}
    for sp in specials:
        if sp["point"]:
            row = by_key[(sp["kind"], sp["branch"], sp["point"])]
            assert float(row["W"]) == float(sp["W"]) and float(row["theta"]) == float(sp["theta"])
            assert row["label"]
    ends = _rows(out / "phase_portraits_branches.csv")
    assert ends and all(r["end_stop_reason"] for r in ends)
    # the equilibria table is the equilibrium part of the phase-portrait table (computed once)
    eq = _rows(out / "equilibria.csv")
    assert eq == [r for r in points if r["kind"] == "equilibrium"]


def test_two_runs_give_byte_identical_csvs(smoke_runs):
    base, _ = smoke_runs
    a = {k: v for k, v in snapshot(base / "a" / "smoke").items() if k.endswith(".csv")}
    b = {k: v for k, v in snapshot(base / "b" / "smoke").items() if k.endswith(".csv")}
    assert a and a == b


# ---- helpers of the real tasks -------------------------------------------------------------------


@dataclass
class FakePoint:
    """TEST DOUBLE of tippe_bif.curve.CurvePoint."""

    label: str
    W: float
    theta: float
    index: int
    test_value: float = 0.0
    note: str = ""


@dataclass
class FakeCurve:
    """TEST DOUBLE of tippe_bif.curve.Curve (only what curve_rows reads)."""

    kind: str
    W: np.ndarray
    theta: np.ndarray
    stable: np.ndarray
    special_points: list = field(default_factory=list)
    stop_reasons: list = field(default_factory=lambda: ["left the window", "step below minimum"])
    closed: bool = False

    def __len__(self):
        return len(self.W)


def test_curve_rows_drop_non_finite_points_and_label_special_points():
    W = np.array([0.0, 0.5, np.nan, 1.5])
    th = np.array([1.0, 1.1, 1.2, 1.3])
    br = FakeCurve(
        "equilibria",
        W,
        th,
        np.array([True, False, True, True]),
        [FakePoint("EP", 0.0, 1.0, 0), FakePoint("LP", 0.5, 1.1, 1, float("nan")), FakePoint("HB", np.nan, 1.2, 2)],
    )
    null = FakeCurve("nullcline dW=0", np.array([1.0, 2.0]), np.array([0.5, 0.6]), np.zeros(2, bool))
    points, specials, ends, notes = curve_rows([br, null], {"model": "viscous", "lam": 0.9})
    assert [r["point"] for r in points if r["kind"] == "equilibrium"] == [0, 1, 3]
    assert [r["label"] for r in points if r["kind"] == "equilibrium"] == ["EP", "LP", ""]
    assert [r["stable"] for r in points if r["kind"] == "nullcline_dW"] == [None, None]
    assert [(s["label"], s["point"], s["test_value"]) for s in specials] == [("EP", 0, 0.0), ("LP", 1, None)]
    assert ends[0]["start_stop_reason"] == "left the window" and ends[0]["end_stop_reason"] == "step below minimum"
    assert ends[0]["end_W"] == 1.5 and ends[0]["points"] == 3
    assert any("1 non-finite curve point" in n for n in notes) and any("special point" in n for n in notes)


def test_chart_regions_follow_the_thresholds():
    chart_plots = importlib.import_module("tippe_bif.plots.stability_chart")  # the module, not its figure function
    rows = [
        {
            "lam": lam,
            "L_upright": (1.0 + lam if lam < 1.2 else None),
            "L_inverted": (4 - lam if lam > 0.8 else None),
            "note": "",
        }
        for lam in np.linspace(0.6, 1.5, 46)
    ]
    regions = {r["text"]: r for r in chart_plots.chart_regions(rows, (0.6, 1.5), (0.0, 6.0))}
    assert set(regions) == set(chart_plots.REGION_TEXT.values())
    inv = regions["upright unstable,\ninverted stable"]
    assert 0.8 < inv["lam"] < 1.2 and inv["L"] > max(1.0 + inv["lam"], 4 - inv["lam"])


def test_every_real_product_plans_its_work_units_for_the_shipped_studies():
    """Planning touches every declaration (units calling the physics by reference, no lookup by name) without
    computing: each planned call of paper and lambda_sweep declares module-level, labelled units."""
    for name in ("paper.yaml", "lambda_sweep.yaml"):
        study = load_study(STUDIES / name)
        plan = plan_tasks(study, study_tasks.TASKS)
        assert {item for item, *_ in plan} == set(study.enabled_outputs())
        for item, product, model, lam in plan:
            units = product.plan(study, model, lam, Results())
            assert all(u.label and "." not in u.fn.__qualname__ for u in units), item
            assert all(importlib.import_module(u.fn.__module__) for u in units)
