"""Figures come from stored products only: `render` redraws what `run` drew without the physics, and the layers
import one way (no module of plots imports the physics; no import circle in study/)."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from test_study_helpers import REPO, run_cli
from tippe_bif.execution import ExecutionSettings
from tippe_bif.study import StudyError, load_study_text, render_study, run_study

SRC = REPO / "src" / "tippe_bif"

SMALL = """\
name: tiny
top: {{alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}}
models: [dry, contensou]
lambdas: [{lams}]
compute: [phase_portraits, comparison]
numerics: {{grid: [21, 19]}}
output: {{formats: [{formats}], dpi: {dpi}}}
"""


def _boom(*args, **kwargs):
    raise AssertionError("the physics was called while rendering")


@pytest.fixture(scope="module")
def stored_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("render")
    study = load_study_text(SMALL.format(lams="0.9", formats="png", dpi=40), "tiny.yaml")
    run_study(study, out_dir=root, execution=ExecutionSettings(workers=1))
    return root, root / "tiny"


def _figures(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((folder / "figures").iterdir())}


def test_render_redraws_the_same_figures_without_the_physics(stored_run, monkeypatch):
    import tippe_bif
    import tippe_bif.analysis.plane_curves as curves  # where the plane curves are computed
    import tippe_bif.model.averaged as averaged
    from tippe_bif.study.products import _common, portraits

    root, folder = stored_run
    drawn_by_run = _figures(folder)
    assert set(drawn_by_run) == {
        "comparison_grid.png",
        "comparison_lam0.9.png",
        "phase_portrait_contensou_lam0.9.png",
        "phase_portrait_dry_lam0.9.png",
    }
    csv_before = {p.name: p.read_bytes() for p in folder.glob("*.csv")}
    for module, names in (
        (averaged, ("averaged_rates", "evaluate_field")),
        (curves, ("equilibrium_branches", "nutation_boundaries", "organising_curves")),
        (tippe_bif, ("averaged_rates", "equilibrium_branches", "nutation_boundaries", "organising_curves")),
        (portraits, ("averaged_field",)),
        (_common, ("traced_curves",)),
    ):
        for name in names:
            monkeypatch.setattr(module, name, _boom)
    same = load_study_text(SMALL.format(lams="0.9", formats="png", dpi=40), "tiny.yaml")
    result = render_study(same, out_dir=root, workers=1)  # in this process, where the physics is disabled
    assert _figures(folder) == drawn_by_run  # the same bytes: run draws from the stored products too
    assert sorted(result.files) == sorted(f"figures/{n}" for n in drawn_by_run)
    render_study(same, out_dir=root, workers=2)  # drawn on two processes: the same files
    assert _figures(folder) == drawn_by_run
    # other formats and dpi: redrawn in seconds, nothing else touched
    restyled = load_study_text(SMALL.format(lams="0.9", formats="png, pdf", dpi=60), "tiny.yaml")
    render_study(restyled, out_dir=root, workers=1)
    figures = _figures(folder)
    assert {n.rsplit(".", 1)[0] for n in figures} == {n.rsplit(".", 1)[0] for n in drawn_by_run}
    assert (
        sum(n.endswith(".pdf") for n in figures) == 4
        and figures["comparison_grid.png"] != drawn_by_run["comparison_grid.png"]
    )
    assert {p.name: p.read_bytes() for p in folder.glob("*.csv")} == csv_before
    record = json.loads((folder / "run.json").read_text())
    assert record["study"]["output"]["dpi"] == 60 and "figures/comparison_grid.pdf" in record["files"]
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]  # no temporary folders left


def test_render_refuses_other_studies_and_missing_results(stored_run, tmp_path):
    root, _ = stored_run
    other = load_study_text(SMALL.format(lams="0.9, 1.1", formats="png", dpi=40), "tiny.yaml")
    with pytest.raises(StudyError, match="different study .*lambdas"):
        render_study(other, out_dir=root)
    with pytest.raises(StudyError, match="no stored results"):
        render_study(other, out_dir=tmp_path)
    (tmp_path / "tiny.yaml").write_text(SMALL.format(lams="0.9", formats="png", dpi=40))
    proc = run_cli("render", "tiny.yaml", "--out", "nowhere", cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1 and "run the study first" in proc.stderr


@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_render_after_run_on_the_command_line(tmp_path):
    """`tippe-bif render` gives the set of figure files `tippe-bif run` gave (the smoke study)."""
    (tmp_path / "smoke.yaml").write_text((REPO / "studies" / "smoke.yaml").read_text())
    assert run_cli("run", "smoke.yaml", "--out", "out", "--workers", "1", cwd=tmp_path).returncode == 0
    after_run = sorted(p.name for p in (tmp_path / "out" / "smoke" / "figures").iterdir())
    proc = run_cli("render", "smoke.yaml", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr and proc.stdout.startswith("tippe-bif: redrew 1 figure file")
    assert sorted(p.name for p in (tmp_path / "out" / "smoke" / "figures").iterdir()) == after_run


# ------------------------------------------------------------------------------------------ the layers
def _imports(path: Path) -> set[str]:
    """Every module a file imports (module level or inside functions), absolute names."""
    package = ".".join(path.relative_to(SRC.parent).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            out.add(base)
            out |= {f"{base}.{a.name}" for a in node.names}
    return out


def test_plots_never_import_the_physics():
    forbidden = ("tippe_bif.model", "tippe_bif.analysis", "tippe_bif.numerics", "tippe_bif.study", "casadi")
    files = sorted((SRC / "plots").glob("*.py"))
    assert len(files) >= 7
    for path in files:
        bad = sorted(m for m in _imports(path) if m.startswith(forbidden))
        assert not bad, f"{path.name} imports {bad}"


def test_no_import_circle_in_study():
    modules = {}
    for path in sorted((SRC / "study").rglob("*.py")):
        name = ".".join(path.relative_to(SRC.parent).with_suffix("").parts)
        modules[name.removesuffix(".__init__")] = path
    graph = {
        name: {m for m in _imports(path) if m in modules and m != name and not name.startswith(m + ".")}
        for name, path in modules.items()
        if not name.endswith("study")  # the package __init__ re-exports everything; its children never import it
    }
    for name, deps in graph.items():
        assert "tippe_bif.study" not in deps, f"{name} imports the package __init__"
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for dep in graph.get(node, ()):
            if state.get(dep) == 1:
                pytest.fail(f"import circle: {' -> '.join(stack + [node, dep])}")
            if dep not in state:
                visit(dep, stack + [node])
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [])


@pytest.mark.parametrize("transparent", [False, True])
def test_png_bytes_are_the_picture_matplotlib_draws(transparent):
    """The PNG encoded by figure_bytes decodes to the pixels of matplotlib's own PNG of the same figure (opaque:
    stored as RGB; a transparent background keeps its alpha), at a size that is not a whole number of pixels."""
    import io

    import numpy as np
    from matplotlib.figure import Figure
    from PIL import Image

    from tippe_bif.study.render import figure_bytes

    fig = Figure(figsize=(3.3, 2.3))  # 2.3 in x 50 dpi: 115 pixels, although 2.3 * 50 < 115 in floating point
    if transparent:
        fig.patch.set_alpha(0.0)
    ax = fig.add_subplot()
    ax.plot([0, 1, 2], [0, 1, 0], "o-")
    ax.set_title("λ = 1.1, Θ (rad)")
    ours = figure_bytes(fig, "png", 50)
    theirs = io.BytesIO()
    fig.savefig(theirs, format="png", dpi=50)
    a, b = Image.open(io.BytesIO(ours)), Image.open(theirs)
    assert a.size == b.size == (165, 115)
    assert a.mode == ("RGBA" if transparent else "RGB") and b.mode == "RGBA"
    assert np.array_equal(np.asarray(a.convert("RGBA")), np.asarray(b))
    assert a.info["dpi"] == b.info["dpi"]
    assert figure_bytes(fig, "png", 50) == ours  # deterministic
