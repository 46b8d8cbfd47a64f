"""The explorer page (`tippe_bif.explorer`): written by run and render from the stored products only, offline,
deterministic, its data the stored numbers; product kinds plug in by a registered section."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import numpy as np
import pytest

from test_study_helpers import REPO, run_cli
from tippe_bif.curve import curves_from_docs
from tippe_bif.execution import ExecutionSettings
from tippe_bif.explorer import Control, Section, build_sections, explorer_page, section, view_key
from tippe_bif.stored import ProductFolder
from tippe_bif.study import load_study_text, render_study, run_study

SMALL = """\
name: tiny
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous, dry]
lambdas: [0.9, 1.1]
compute: [phase_portraits]
numerics: {grid: [25, 21]}
output: {formats: [FORMATS], dpi: 40}
"""


def page_data(text: str) -> dict:
    m = re.search(r"<script type='application/json' id='explorer-data'>(.*?)</script>", text, re.S)
    assert m, "no data block in the page"
    return json.loads(m.group(1))


@pytest.fixture(scope="module")
def run_with_page(tmp_path_factory):
    root = tmp_path_factory.mktemp("explorer")
    study = load_study_text(SMALL.replace("FORMATS", "png, html"), "tiny.yaml")
    run_study(study, out_dir=root, execution=ExecutionSettings(workers=1))
    return root, root / "tiny"


def test_run_writes_an_offline_page_listed_in_the_record(run_with_page):
    root, folder = run_with_page
    page = (folder / "index.html").read_text(encoding="utf-8")
    record = json.loads((folder / "run.json").read_text(encoding="utf-8"))
    assert "index.html" in record["files"]
    # self-contained: no element loads anything (no src/href to a URL or a file), plotly.js is embedded
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", page)
    assert "plotly.js v" in page and page.count("<script") == 3
    assert "figures/" not in page  # the portraits are interactive, not the static PNGs
    # the notes of the run and the study as run are shown
    for note in record["notes"]:
        assert note.replace("'", "&#x27;") in page or note in page
    assert "lambdas:" in page and "phase_portraits: true" in page


def test_portrait_views_carry_the_stored_numbers(run_with_page):
    root, folder = run_with_page
    data = page_data((folder / "index.html").read_text(encoding="utf-8"))
    (portraits,) = [s for s in data["sections"] if s["title"].startswith("Phase portraits")]
    law, lam = portraits["controls"]
    assert law["values"] == ["viscous", "dry"] and lam["kind"] == "slider" and lam["values"] == ["0.9", "1.1"]
    products = ProductFolder(folder)
    assert set(portraits["views"]) == {f"{m}|{x}" for m in ("viscous", "dry") for x in ("0.9", "1.1")}
    for model in ("viscous", "dry"):
        for x in ("0.9", "1.1"):
            view = portraits["views"][f"{model}|{x}"]
            field = products.arrays(f"portraits/{model}_lam{x}")
            meta = products.json(f"portraits/{model}_lam{x}")
            growth = next(t for t in view["data"] if t["type"] == "contour" and "grows" in t["name"])
            z = np.array([[np.nan if v is None else v for v in row] for row in growth["z"]], float)
            c = np.asarray(field["c"], float)
            assert z.shape == c.shape
            np.testing.assert_allclose(z, c, rtol=1e-3, atol=1e-6)  # stored to 4 digits; NaN where the grid is NaN
            assert np.array_equal(np.isnan(z), np.isnan(c))
            # every stored equilibrium point is drawn, in the stable trace iff it is stable (dashed iff unstable)
            drawn: dict[bool, list] = {True: [], False: []}
            for t in view["data"]:
                if t.get("name", "").startswith("rolling precession"):
                    want = t["line"]["dash"] == "solid"
                    for px, py, cd in zip(t["x"], t["y"], t["customdata"]):
                        if px is not None and cd[0] == ("stable" if want else "unstable"):
                            drawn[want].append((px, py))
            for br in curves_from_docs(meta["equilibria"]):
                for W, T, st in zip(br.W, br.theta, br.stable):
                    if np.isfinite(W):
                        pts = np.array(drawn[bool(st)], float).reshape(-1, 2)
                        assert len(pts) and np.min(np.hypot(pts[:, 0] - W, pts[:, 1] - T)) < 1e-5 * (1 + abs(W))
            labels = {lab for t in view["data"] for lab in t.get("text", [])}
            stored = {sp.label for br in curves_from_docs(meta["equilibria"]) for sp in br.special_points}
            assert labels == stored - {"EP"}  # LP/BP/HB labelled, end points not


def test_the_laws_side_by_side_one_legend_group_per_law(run_with_page):
    root, folder = run_with_page
    data = page_data((folder / "index.html").read_text(encoding="utf-8"))
    (overlay,) = [s for s in data["sections"] if s["title"].startswith("The friction laws")]
    assert set(overlay["views"]) == {"0.9", "1.1"}
    products = ProductFolder(folder)
    for x, view in overlay["views"].items():
        groups = {t["legendgroup"] for t in view["data"]}
        assert groups == {"viscous", "dry"}  # a legend click switches a whole law
        for model in ("viscous", "dry"):
            meta = products.json(f"portraits/{model}_lam{x}")
            n_bnd = sum(int(np.isfinite(b.W).sum()) for b in curves_from_docs(meta["boundaries"]))
            drawn = sum(
                v is not None
                for t in view["data"]
                if t["legendgroup"] == model and t["name"].endswith("boundary")
                for v in t["x"]
            )
            assert drawn == n_bnd  # every stored boundary point, nothing else


def test_render_html_uses_only_the_products_and_is_deterministic(run_with_page, monkeypatch):
    import tippe_bif
    import tippe_bif.analysis.plane_curves as curves  # where the plane curves are computed
    import tippe_bif.model.averaged as averaged

    root, folder = run_with_page
    first = (folder / "index.html").read_bytes()
    for module, names in (
        (averaged, ("averaged_rates", "evaluate_field")),
        (curves, ("equilibrium_branches", "nutation_boundaries", "organising_curves")),
        (tippe_bif, ("averaged_rates", "equilibrium_branches", "nutation_boundaries")),
    ):
        for name in names:
            monkeypatch.setattr(module, name, lambda *a, **k: (_ for _ in ()).throw(AssertionError("physics called")))
    study = load_study_text(SMALL.replace("FORMATS", "png, html"), "tiny.yaml")
    (folder / "index.html").unlink()
    result = render_study(study, out_dir=root, workers=1)
    assert "index.html" in result.files
    assert (folder / "index.html").read_bytes() == first  # run and render write the same page
    record = json.loads((folder / "run.json").read_text(encoding="utf-8"))
    assert record["files"].count("index.html") == 1


def test_cli_render_html_and_the_formats_key(run_with_page, tmp_path):
    root, folder = run_with_page
    study_file = tmp_path / "tiny.yaml"
    study_file.write_text(SMALL.replace("FORMATS", "png"), encoding="utf-8")
    (folder / "index.html").unlink()
    proc = run_cli("render", str(study_file), "--out", str(root))
    assert proc.returncode == 0 and not (folder / "index.html").exists()  # not asked for
    proc = run_cli("render", str(study_file), "--out", str(root), "--html")
    assert proc.returncode == 0, proc.stderr
    assert (folder / "index.html").is_file() and "index.html" in proc.stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text(SMALL.replace("FORMATS", "png, htm"), encoding="utf-8")
    proc = run_cli("render", str(bad), "--out", str(root))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "output.formats" in proc.stderr and "html" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_a_product_kind_plugs_in_with_one_function(tmp_path):
    from tippe_bif.explorer import SECTIONS

    run = tmp_path / "r"
    (run / "products" / "foo").mkdir(parents=True)
    (run / "products" / "bar").mkdir(parents=True)
    (run / "products" / "foo" / "a.json").write_text(json.dumps({"x": [1, 2], "y": [3, 4]}))
    (run / "products" / "bar" / "b.json").write_text("{}")
    (run / "products" / "figures.json").write_text(json.dumps([{"stem": "bar_b", "renderer": "bar:render_b"}]))
    (run / "figures").mkdir()
    (run / "figures" / "bar_b.png").write_bytes(b"\x89PNG")
    (run / "run.json").write_text(json.dumps({"study": {"name": "r"}, "notes": ["a note <b>"]}))

    @section("foo", order=1)
    def foo_section(products, names):
        d = products.json(names[0])
        return Section("Foo", controls=[Control("k", "k", [1])], views={view_key(1): {"data": [d], "layout": {}}})

    try:
        sections = build_sections(run)
        assert [s.title for s in sections] == ["Foo", "bar"]
        assert sections[0].views["1"]["data"] == [{"x": [1, 2], "y": [3, 4]}]
        assert sections[1].images == ["figures/bar_b.png"]  # a kind without a section: its static figures
        page = explorer_page(run)
        assert "a note &lt;b&gt;" in page and "<img" not in page.split("explorer-data")[0]
    finally:
        SECTIONS.pop("foo")


@pytest.mark.parametrize("name", ["lambda_sweep", "inversion_atlas", "validate", "classification", "big_atlas"])
def test_the_shipped_products_build_sections(name):
    """Every interactive section of the shipped kinds builds from the stored results, views for every control."""
    sections = build_sections(REPO / "results" / name)
    assert sections
    for s in sections:
        assert s.views or s.images, s.title
        keys = set(s.views)
        for k in keys:
            assert len(k.split("|")) >= len(s.controls) or s.title.startswith("Full motion")
        json.dumps(s.views, allow_nan=False)  # no NaN in the data: gaps are nulls
    if name == "inversion_atlas":
        (maps,) = sections
        stored = json.loads((REPO / "results" / name / "products" / "outcome_map" / "viscous.json").read_text())
        heat = maps.views["viscous"]["data"][0]
        cells = [c for row in heat["customdata"] for c in row if c is not None]
        assert len(cells) == len(stored["rows"]) and sorted(c[0] for c in cells) == sorted(
            r["final"] for r in stored["rows"]
        )
    if name == "big_atlas":  # an adaptive map: its whole fine grid is coloured, every computed cell has a readout
        (maps,) = sections
        folder = REPO / "results" / name / "products" / "outcome_map"
        stored = json.loads((folder / "viscous.json").read_text())
        with np.load(folder / "viscous_fine.npz") as fine:
            classes = fine["classes"]
        heat = maps.views["viscous"]["data"][0]
        assert np.array_equal(np.array(heat["z"], dtype=float), classes.astype(float))
        cells = [c for row in heat["customdata"] for c in row if c is not None]
        assert len(cells) == len(stored["rows"])
    if name == "classification":  # the regions are the stored node classes; every stored curve is drawn
        (chart,) = sections
        stored = json.loads((REPO / "results" / name / "products" / "parameter_chart" / "viscous.json").read_text())
        data = chart.views["viscous"]["data"]
        assert np.array_equal(np.array(data[0]["z"], dtype=float), np.array(stored["region_codes"], dtype=float))
        assert {tuple(d["x"][:3]) for d in data[1:-1]} == {
            tuple(float(f"{v:.7g}") for v in c["x"][:3]) for c in stored["curves"]
        }


def test_the_explorer_imports_no_physics():
    root = REPO / "src" / "tippe_bif" / "explorer"
    for path in root.glob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                assert not n.startswith(("tippe_bif.model", "tippe_bif.analysis", "tippe_bif.numerics")), (
                    path.name,
                    n,
                )
                assert n != "casadi", path.name
    assert Path(root / "page.py").is_file()
