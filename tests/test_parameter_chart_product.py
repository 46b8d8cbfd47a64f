"""The parameter chart through the study runner: tables, products and figure; redrawn from the products alone;
its study keys' errors name the key."""

import csv
import json
import textwrap

import numpy as np
import pytest

from tippe_bif.execution import ExecutionSettings
from tippe_bif.study import StudyError, load_study_text, render_study, run_study

STUDY = textwrap.dedent(
    """
    name: ci_chart
    models: [viscous, contensou]
    lambdas: [0.9, 1.1]
    compute: [parameter_chart]
    parameter_chart:
      x: {name: alpha, min: 0.02, max: 0.4, n: 6}
      y: {name: lam, min: 0.7, max: 1.5, n: 5}
      L: 3.0
    output: {formats: [png], dpi: 40}
    """
)


def _rows(path):
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_chart_tables_products_and_render(tmp_path):
    study = load_study_text(STUDY, "ci_chart.yaml")
    run_study(study, out_dir=tmp_path, execution=ExecutionSettings(workers=1))
    folder = tmp_path / "ci_chart"
    cells = _rows(folder / "parameter_chart.csv")
    assert len(cells) == 30 and {r["model"] for r in cells} == {"viscous"}  # no chart for Contensou
    for r in cells:  # the regions follow the closed-form group borders lam = 1/(1 -+ alpha)
        lam, alpha = float(r["lam"]), float(r["alpha"])
        group = "I" if lam >= 1 / (1 - alpha) else "II" if lam > 1 / (1 + alpha) else "III"
        assert r["ueda_group"] == group and r["region"] == f"{group}, {r['tilted_family']}"
    loci = _rows(folder / "parameter_chart_loci.csv")
    kinds = {(r["curve"], r["note"].split(":")[0]) for r in loci}
    assert ("BP0", "L -> infinity") in kinds and ("BPpi", "L -> infinity") in kinds and ("LP-BP", "upright") in kinds
    assert {"BP0", "BPpi", "LP"} <= {r["curve"] for r in loci if not r["note"].startswith("L ->")}
    tops = [r for r in _rows(folder / "parameter_chart_points.csv") if r["label"] == "top"]
    assert sorted(float(r["lam"]) for r in tops) == [0.9, 1.1]
    product = json.loads((folder / "products" / "parameter_chart" / "viscous.json").read_text())
    assert np.asarray(product["region_codes"]).shape == (5, 6)
    notes = json.loads((folder / "run.json").read_text())["notes"]
    assert any("contensou friction has no rolling precessions" in n for n in notes)
    figure = folder / "figures" / "parameter_chart_viscous.png"
    assert figure.stat().st_size > 1000
    figure.unlink()
    render_study(study, out_dir=tmp_path)  # from the stored products only
    assert figure.exists()


@pytest.mark.parametrize(
    "section, message",
    [
        ("{x: {name: alpha, min: 0.1, max: 0.5}, y: {name: alpha, min: 0.1, max: 0.5}}", "must differ"),
        ("{x: {name: alpha, min: 0.1, max: 1.5}, y: {name: lam, min: 0.6, max: 1.5}}", "alpha"),
        ("{x: {name: alpha, min: 0.1, max: 0.5}, y: {name: mu, min: 1, max: 5}}", "lam"),
        ("{x: {name: beta, min: 0.1, max: 0.5}, y: {name: lam, min: 0.6, max: 1.5}}", "name"),
        ("{x: {name: alpha, min: 0.1, max: 0.5, n: 1}, y: {name: lam, min: 0.6, max: 1.5}}", "n"),
    ],
)
def test_bad_chart_keys_name_the_key(section, message):
    with pytest.raises(StudyError) as err:
        load_study_text(f"name: c\ncompute: [parameter_chart]\nparameter_chart: {section}\n", "c.yaml")
    text = str(err.value)
    assert "parameter_chart" in text and message in text and "\n" not in text.strip()


@pytest.mark.slow
def test_outcome_map_in_the_chart_plane_carries_the_chart_curves(tmp_path):
    """An outcome map with axes alpha and lam at a fixed spin: full runs per cell, the chart's curves as its lines."""
    text = textwrap.dedent(
        """
        name: ci_chart_map
        models: [viscous]
        top: {eps: 0.3}
        compute: [outcome_map]
        outcome_map:
          x: {name: alpha, min: 0.1, max: 0.3, n: 2}
          y: {name: lam, min: 0.7, max: 1.3, n: 2}
          spin: 5.0
          t_max: 60.0
        output: {formats: [png], dpi: 40}
        """
    )
    study = load_study_text(text, "ci_chart_map.yaml")
    run_study(study, out_dir=tmp_path, execution=ExecutionSettings(workers=1))
    folder = tmp_path / "ci_chart_map"
    rows = _rows(folder / "outcome_map.csv")
    assert len(rows) == 4 and {float(r["spin"]) for r in rows} == {5.0}
    lines = json.loads((folder / "products" / "outcome_map" / "viscous.json").read_text())["lines"]
    assert {"group_border_upright", "group_border_inverted", "lp_bp_upright"} <= set(lines)
    alpha, lam = np.asarray(lines["group_border_inverted"]["x"]), np.asarray(lines["group_border_inverted"]["y"])
    np.testing.assert_allclose(lam, 1 / (1 + alpha), atol=1e-10)
    assert (folder / "figures" / "outcome_map_viscous.png").exists()
