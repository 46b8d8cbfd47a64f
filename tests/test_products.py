"""The product declaration: one `Product` per compute item, results passed in, a missing result an error.

`SQUARES` below is a TEST DOUBLE product (made-up numbers, no physics), declared exactly as a real product is: its
work units, how it assembles their results, its scope.  It is never registered outside these tests.  The last
tests read the real declarations from outside: the compute section and the renderer list are made from the one
product list, and no product reaches its physics through a name.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from tippe_bif.execution import Unit
from tippe_bif.study import (
    PRODUCTS,
    MissingResult,
    Product,
    Results,
    TaskError,
    TaskOutput,
    compute_product,
    load_study_text,
    run_study,
)

SRC = Path(__file__).resolve().parents[1] / "src" / "tippe_bif"
STUDY = "name: squares\nmodels: [viscous, dry]\nlambdas: [0.5, 1.5]\ncompute: [equilibria]\noutput: {formats: [png]}\n"


# ---- the test double ------------------------------------------------------------------------------------------
def square(x: float) -> float:
    """WORK UNIT of the test double (module level: picklable, keyed by its qualified name)."""
    return x * x


def square_units(study, model, lam):
    return [Unit(square, {"x": lam}, label=f"square lam={lam:g}")]


def assemble_squares(study, model, lam, results):
    """TEST DOUBLE: one row, the square of lam read from the results passed in."""
    return TaskOutput({"equilibria": [{"square": results[square_units(study, model, lam)[0]]}]})


SQUARES = Product("equilibria", "model_lambda", assemble_squares, square_units)


def assemble_forgetting_a_unit(study, model, lam, results):
    """TEST DOUBLE: asks for a unit it never declared (lam + 10)."""
    return TaskOutput({"equilibria": [{"square": results[Unit(square, {"x": lam + 10}, label="the forgotten one")]}]})


FORGETFUL = Product("equilibria", "model_lambda", assemble_forgetting_a_unit, square_units)


def doubling_units(study, model, lam, results):
    """TEST DOUBLE staged planning: x = 1, then 2 once 1 is in, ... up to 8 (each planned from the last result)."""
    x = 1.0
    units = [Unit(square, {"x": x}, label="x=1")]
    while units[-1] in results and x < 8:
        x = 2 * x
        units.append(Unit(square, {"x": x}, label=f"x={x:g}"))
    return units


def assemble_doubling(study, model, lam, results):
    plan = doubling_units(study, model, lam, results)
    return TaskOutput({"equilibria": [{"x": u.kwargs["x"], "square": results[u]} for u in plan]})


DOUBLING = Product("equilibria", "model", assemble_doubling, doubling_units, staged=True)


@pytest.fixture
def study():
    return load_study_text(STUDY, "squares.yaml")


# ---- results passed in ----------------------------------------------------------------------------------------
def test_compute_product_runs_the_units_and_passes_their_results(study):
    out = compute_product(SQUARES, study, "dry", 1.5)
    assert out.tables == {"equilibria": [{"square": 2.25}]}


def test_a_missing_unit_result_is_an_error_naming_the_unit(study):
    with pytest.raises(MissingResult, match="the forgotten one"):
        compute_product(FORGETFUL, study, "dry", 0.5)
    with pytest.raises(MissingResult, match="square lam=0.5"):
        Results()[square_units(study, "dry", 0.5)[0]]


def test_a_run_with_a_missing_unit_result_fails_naming_the_unit_and_keeps_nothing(study, tmp_path):
    with pytest.raises(TaskError, match=r"equilibria \(viscous, lam=0\.5\): MissingResult: .*the forgotten one"):
        run_study(study, out_dir=tmp_path, tasks={"equilibria": FORGETFUL})
    # no results folder, no partial folder: only the unit cache, kept so that the next run resumes
    assert [p.name for p in tmp_path.iterdir()] == [".squares.cache"]


def test_the_runner_passes_the_results_of_the_units_it_ran(study, tmp_path):
    run_study(study, out_dir=tmp_path, tasks={"equilibria": SQUARES})
    lines = (tmp_path / "squares" / "equilibria.csv").read_text().splitlines()
    assert lines == ["model,lam,square", "viscous,0.5,0.25", "viscous,1.5,2.25", "dry,0.5,0.25", "dry,1.5,2.25"]


def test_a_staged_product_plans_from_the_results_so_far_alone_and_in_a_run(study, tmp_path):
    expected = [{"x": x, "square": x * x} for x in (1.0, 2.0, 4.0, 8.0)]
    assert compute_product(DOUBLING, study, "dry").tables == {"equilibria": expected}
    events = []
    run_study(study, out_dir=tmp_path, tasks={"equilibria": DOUBLING}, progress=events.append)
    lines = (tmp_path / "squares" / "equilibria.csv").read_text().splitlines()
    assert lines[1:] == [f"{m},{x!r},{x * x!r}" for m in ("viscous", "dry") for x in (1.0, 2.0, 4.0, 8.0)]
    batches = [e.total for e in events if e.phase == "units" and e.index == e.total]
    assert batches == [1, 1, 1, 1]  # four batches of one new unit (the two laws share their units)


# ---- the real declarations ------------------------------------------------------------------------------------
def test_the_compute_section_and_the_renderer_list_are_made_from_the_product_list():
    from tippe_bif.study import COMPUTE_ITEMS, TASKS
    from tippe_bif.study.products import RENDER_MODULES
    from tippe_bif.study.schema import Compute

    names = [p.name for p in PRODUCTS]
    assert list(COMPUTE_ITEMS) == names == list(Compute.model_fields) == list(TASKS)
    assert len(set(names)) == len(names)
    plots = {p.stem for p in (SRC / "plots").glob("*.py") if not p.stem.startswith("_")}
    assert set(RENDER_MODULES) <= plots
    # every plots module that draws a product (defines a renderer) is declared by one
    drawing = {m for m in plots if re.search(r"^def render_", (SRC / "plots" / f"{m}.py").read_text(), re.M)}
    assert drawing - set(RENDER_MODULES) == set()


def test_an_item_whose_input_is_missing_is_refused_with_the_products_own_rule():
    from tippe_bif.study import StudyError

    with pytest.raises(StudyError, match=r"compute\.boundary_topology: needs 'lambda_range'"):
        load_study_text("name: x\nlambdas: [0.9]\ncompute: [boundary_topology]\n", "x.yaml")
    with pytest.raises(StudyError, match=r"compute\.comparison: needs at least 2 models"):
        load_study_text("name: x\nmodels: [dry]\nlambdas: [0.9]\ncompute: [comparison]\n", "x.yaml")


def test_no_product_reaches_its_physics_through_a_name():
    """Read from outside: no product module imports importlib or calls a name-to-function lookup."""
    for path in sorted((SRC / "study" / "products").glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                assert "importlib" not in names, path.name
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in ("physics", "resolve_requirement", "__import__"), path.name


def test_the_documented_compute_items_are_the_declared_products():
    """docs/study-format.md's table of compute items names each product of the list once, and nothing else."""
    import re

    text = (SRC.parents[1] / "docs" / "study-format.md").read_text()
    table = text.split("### `compute` items and their defaults", 1)[1].split("\n\n", 2)[1]
    documented = re.findall(r"^\| `([a-z_]+)`", table, flags=re.M)
    assert sorted(documented) == sorted(p.name for p in PRODUCTS)
