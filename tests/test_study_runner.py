"""The runner, driven by injected fake tasks.

Every `fake_*` function below is a TEST DOUBLE: it produces made-up rows so that the loop, the
tidy CSVs, the atomic swap and the failure handling can be checked without the physics layer.
They are never registered outside these tests.
"""

from __future__ import annotations

import json

import pytest

from test_study_helpers import snapshot
from tippe_bif.study import (
    FigureSpec,
    OutputFolderError,
    Product,
    TaskError,
    TaskOutput,
    load_study_text,
    plan_tasks,
    run_study,
)

STUDY_TEXT = """\
name: fake-run
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous, dry]
lambdas: [0.6, 1.1]
lambda_range: {min: 0.6, max: 1.5, points: 4}
compute: [equilibria, stability_chart, comparison]
output: {formats: [png]}
"""


# ---- test doubles -------------------------------------------------------------------------


def fake_equilibria(study, model, lam):
    """TEST DOUBLE: two points per (model, lam), values depending only on the inputs."""
    rows = [
        {"branch": 0, "point": k, "W": lam * (k + 1) / 3.0, "theta": 0.1 + 0.2 * k, "stable": k == 0} for k in range(2)
    ]
    return TaskOutput({"equilibria": rows, "equilibria_special_points": [{"branch": 0, "label": "fold", "W": lam}]})


def fake_range(study, model, lam):
    """TEST DOUBLE: one row per lambda of the range (scope 'model')."""
    assert lam is None
    return [{"lam": x, "theta": x / 7.0, "stable": x < 1} for x in study.range_lambdas()], {}


def fake_comparison(study, model, lam):
    """TEST DOUBLE: scope 'lambda', rows carry their own model column; a stored product and a real figure of it."""
    assert model is None
    rows = [{"model": m, "W": 1.0 / 3.0, "theta": lam} for m in study.models]
    product = {f"fake/line_lam{lam:g}.json": {"x": [0.0, 1.0], "y": [0.0, lam]}}
    figure = FigureSpec("test_study_runner:render_fake_line", {"product": f"fake/line_lam{lam:g}"})
    return TaskOutput({"comparison": rows}, {f"comparison_lam{lam:g}": figure}, [], product)


def render_fake_line(products, *, product):
    """TEST DOUBLE renderer: draws the stored line."""
    from matplotlib.figure import Figure

    data = products.json(product)
    fig = Figure(figsize=(2, 2))
    fig.add_subplot().plot(data["x"], data["y"])
    return fig


def without_units(fn):
    """An assemble function of a TEST DOUBLE product that needs no unit results."""
    return lambda study, model, lam, results: fn(study, model, lam)


FAKE_TASKS = {
    "equilibria": fake_equilibria,  # a bare function: scope model_lambda, no units
    "stability_chart": Product("stability_chart", "model", without_units(fake_range)),
    "comparison": Product("comparison", "lambda", without_units(fake_comparison)),
}


class FakeFailure(RuntimeError):
    pass


def failing_registry(fail_at: int):
    """TEST DOUBLE registry whose equilibria task raises on its fail_at-th call."""
    calls = {"n": 0}

    def fake_failing_equilibria(study, model, lam):
        calls["n"] += 1
        if calls["n"] == fail_at:
            raise FakeFailure("solver blew up (test double)")
        return fake_equilibria(study, model, lam)

    return {**FAKE_TASKS, "equilibria": fake_failing_equilibria}, calls


# ---- tests ---------------------------------------------------------------------------------


@pytest.fixture
def study():
    return load_study_text(STUDY_TEXT, "fake.yaml")


def test_plan_order_and_scopes(study):
    plan = [(n, m, lam) for n, _, m, lam in plan_tasks(study, FAKE_TASKS)]
    assert plan == [
        ("equilibria", "viscous", 0.6),
        ("equilibria", "viscous", 1.1),
        ("stability_chart", "viscous", None),
        ("equilibria", "dry", 0.6),
        ("equilibria", "dry", 1.1),
        ("stability_chart", "dry", None),
        ("comparison", None, 0.6),
        ("comparison", None, 1.1),
    ]


def test_missing_task_for_an_enabled_item_is_an_error(study):
    with pytest.raises(KeyError, match="comparison"):
        plan_tasks(study, {"equilibria": fake_equilibria, "stability_chart": fake_range})


def test_run_writes_tidy_csvs_figures_and_record(study, tmp_path):
    events = []
    result = run_study(study, out_dir=tmp_path, progress=events.append, tasks=FAKE_TASKS, study_file="fake.yaml")
    out = tmp_path / "fake-run"
    assert result.out_dir == out
    lines = (out / "equilibria.csv").read_text().splitlines()
    assert lines[0] == "model,lam,branch,point,W,theta,stable"
    assert lines[1] == "viscous,0.6,0,0,0.19999999999999998,0.1,true"
    assert len(lines) == 1 + 2 * 2 * 2  # header + models x lambdas x points
    assert (out / "stability_chart.csv").read_text().splitlines()[0] == "model,lam,theta,stable"
    assert (out / "comparison.csv").read_text().splitlines()[0] == "model,lam,W,theta"
    assert (out / "equilibria_special_points.csv").exists()
    assert (out / "figures" / "comparison_lam0.6.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "products" / "fake" / "line_lam1.1.json").read_text()) == {
        "x": [0.0, 1.0],
        "y": [0.0, 1.1],
    }
    assert "[8/8] comparison (lam=1.1) done in" in (out / "run.log").read_text()
    record = json.loads((out / "run.json").read_text())
    assert record["study"]["name"] == "fake-run" and record["study"]["top"]["mu"] == 2.25
    assert set(record["versions"]) >= {"casadi", "numpy", "scipy", "tippe_bif"}
    volatile = json.loads((out / "timings.json").read_text())
    assert len(volatile["timings"]) == 8 and all("seconds" in t for t in volatile["timings"])
    assert "timings" not in record and "started_at" not in record and "execution" not in record
    assert sorted(result.files) == sorted(record["files"])
    # progress: a start and a done event per task, in order, then one per figure drawn
    task_events = [e for e in events if e.phase in ("start", "done")]
    assert [(e.index, e.phase) for e in task_events][:2] == [(1, "start"), (1, "done")] and len(task_events) == 16
    assert [(e.index, e.total, e.phase) for e in events[16:]] == [(1, 2, "render"), (2, 2, "render")]
    # no temporary folders left next to the results
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fake-run"]


def test_csvs_carry_no_timings_and_two_runs_are_byte_identical(study, tmp_path):
    run_study(study, out_dir=tmp_path / "a", tasks=FAKE_TASKS)
    run_study(study, out_dir=tmp_path / "b", tasks=FAKE_TASKS)
    a = {k: v for k, v in snapshot(tmp_path / "a").items() if k.endswith(".csv")}
    b = {k: v for k, v in snapshot(tmp_path / "b").items() if k.endswith(".csv")}
    assert a and a == b
    # rerunning into the same folder replaces it with identical CSVs
    record = (tmp_path / "a" / "fake-run" / "run.json").read_bytes()
    run_study(study, out_dir=tmp_path / "a", tasks=FAKE_TASKS)
    assert {k: v for k, v in snapshot(tmp_path / "a").items() if k.endswith(".csv")} == a
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["fake-run"]
    # ... and the same run.json: the timings, dates and the machine are in timings.json (not committed)
    assert (tmp_path / "a" / "fake-run" / "run.json").read_bytes() == record
    assert (tmp_path / "b" / "fake-run" / "run.json").read_bytes() == record


@pytest.mark.parametrize("fail_at", [1, 3])
def test_a_failing_task_leaves_previous_results_untouched(study, tmp_path, fail_at):
    run_study(study, out_dir=tmp_path, tasks=FAKE_TASKS)
    (tmp_path / "fake-run" / "notes.txt").write_text("user notes")
    before = snapshot(tmp_path)
    registry, calls = failing_registry(fail_at)
    with pytest.raises(TaskError, match=r"equilibria \(\w+, lam=[\d.]+\): FakeFailure") as info:
        run_study(study, out_dir=tmp_path, tasks=registry)
    assert isinstance(info.value.original, FakeFailure)
    assert calls["n"] == fail_at
    assert snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fake-run"]


def test_a_failing_first_run_leaves_nothing(study, tmp_path):
    registry, _ = failing_registry(2)
    with pytest.raises(TaskError):
        run_study(study, out_dir=tmp_path, tasks=registry)
    assert list(tmp_path.iterdir()) == []


def test_failing_figure_and_bad_return_value_are_task_errors(study, tmp_path):
    def fake_bad_figure(study, model, lam):
        """TEST DOUBLE: a figure whose stored product does not exist, and one that is not a FigureSpec."""
        return TaskOutput(
            {"equilibria": [{"W": 1.0}]}, {"broken": FigureSpec("portraits:render_portrait", {"portrait": "none"})}
        )

    def fake_callable_figure(study, model, lam):
        """TEST DOUBLE: a figure drawn by a callable instead of from a stored product (not allowed)."""
        return TaskOutput({"equilibria": [{"W": 1.0}]}, {"drawn": lambda: None})

    def fake_bad_return(study, model, lam):
        """TEST DOUBLE: returns the wrong type."""
        return 42

    for fn in (fake_bad_figure, fake_callable_figure, fake_bad_return):
        with pytest.raises(TaskError):
            run_study(study, out_dir=tmp_path, tasks={**FAKE_TASKS, "equilibria": fn})
        assert list(tmp_path.iterdir()) == []


def test_unwritable_output_is_detected_before_any_task_runs(study, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("keep me")
    registry, calls = failing_registry(10**9)
    for out in (blocker, blocker / "sub"):
        with pytest.raises(OutputFolderError, match="a-file"):
            run_study(study, out_dir=out, tasks=registry)
    (tmp_path / "root").mkdir()
    (tmp_path / "root" / "fake-run").write_text("a file where the results folder should be")
    with pytest.raises(OutputFolderError, match="not a folder"):
        run_study(study, out_dir=tmp_path / "root", tasks=registry)
    assert calls["n"] == 0
    assert blocker.read_text() == "keep me"


def test_work_units_are_run_once_and_shared(study, tmp_path):
    """Two calls declaring the same unit get one computation; the results are passed to the product's assembly."""
    from tippe_bif.execution import Unit

    calls = []

    def units_of(study, model, lam):
        return [Unit(_square, {"x": lam}, label=f"square {lam}")]

    def task(study, model, lam, results):
        value = results[units_of(study, model, lam)[0]]
        calls.append(value)
        return TaskOutput({"equilibria": [{"sq": value}]})

    registry = {
        **FAKE_TASKS,
        "equilibria": Product("equilibria", "model_lambda", task, units_of),
    }
    events = []
    run_study(study, out_dir=tmp_path, tasks=registry, progress=events.append)
    unit_events = [e for e in events if e.phase == "units"]
    assert [e.index for e in unit_events] == [1, 2] and unit_events[-1].total == 2  # 2 lambdas, shared by 2 models
    assert calls == [0.36, 1.2100000000000002, 0.36, 1.2100000000000002]
    lines = (tmp_path / "fake-run" / "equilibria.csv").read_text().splitlines()
    assert lines[1:] == [
        "viscous,0.6,0.36",
        "viscous,1.1,1.2100000000000002",
        "dry,0.6,0.36",
        "dry,1.1,1.2100000000000002",
    ]
    assert not (tmp_path / ".fake-run.cache").exists()  # the cache is deleted after a successful run


def _square(x):
    """A work unit for the tests above (module level: picklable)."""
    return x * x


def test_default_registry_covers_every_compute_item():
    from tippe_bif.study import COMPUTE_ITEMS, TASKS

    assert set(TASKS) == set(COMPUTE_ITEMS)
    assert all(name == product.name for name, product in TASKS.items())


def test_the_next_run_removes_the_partial_folders_of_a_killed_run_but_not_those_of_a_live_one(study, tmp_path):
    import subprocess
    import sys

    killed = tmp_path / ".fake-run.partial-deadbeef-p4194303"  # above Linux's pid_max: no such process
    older = tmp_path / ".fake-run.partial-0123abcd"  # written before the owner's pid was recorded
    live_owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = tmp_path / f".fake-run.partial-cafe0000-p{live_owner.pid}"
        other_study = tmp_path / ".another.partial-deadbeef-p4194303"
        for folder in (killed, older, live, other_study):
            folder.mkdir()
            (folder / "table.csv").write_text("a\n1\n")
        run_study(study, out_dir=tmp_path, tasks=FAKE_TASKS)
        assert not killed.exists() and not older.exists()
        assert live.exists() and other_study.exists()
        assert (tmp_path / "fake-run").is_dir()
        assert [p.name for p in tmp_path.glob(".fake-run.partial-*")] == [live.name]  # the run left none of its own
    finally:
        live_owner.kill()
        live_owner.wait()
