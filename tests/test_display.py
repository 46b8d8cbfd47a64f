"""Result objects in a notebook: their tables are the studies' CSV rows (checked against the shipped results, computed
by the study pipeline), they draw themselves, and the progress bars appear only when asked."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import tippe_bif as tb
from test_study_helpers import REPO

pd = pytest.importorskip("pandas")


def _csv(path, **match):
    with open(REPO / path, encoding="utf-8") as fh:
        return [r for r in csv.DictReader(fh) if all(r[k] == v for k, v in match.items())]


def test_curve_table_is_the_study_csv():
    """equilibrium_branches(...).to_frame() has the rows of results/paper/equilibria.csv at (viscous, λ = 1.1)."""
    eq = tb.equilibrium_branches("viscous", lam=1.1, window=(-5.0, 5.0, 0.05, 3.0916))
    assert isinstance(eq, list) and isinstance(eq, tb.CurveList)
    frame = eq.to_frame()
    stored = _csv("results/paper/equilibria.csv", model="viscous", lam="1.1")
    assert set(frame.columns) <= set(stored[0]) and {"W", "theta", "stable", "label", "kind", "point"} <= set(
        frame.columns
    )
    assert list(frame.columns) == [c for c in stored[0] if c in frame.columns]  # the CSV's column order
    assert len(frame) == len(stored)
    np.testing.assert_allclose(frame["W"], [float(r["W"]) for r in stored], rtol=0, atol=1e-9)
    np.testing.assert_allclose(frame["theta"], [float(r["theta"]) for r in stored], rtol=0, atol=1e-9)
    assert [bool(v) for v in frame["stable"]] == [r["stable"] == "true" for r in stored]
    assert list(frame["label"]) == [r["label"] for r in stored]
    html = eq._repr_html_()
    assert "<img src='data:image/png;base64," in html and "LP" in html
    one = eq[1].to_frame()  # a single curve: the rows of its branch
    assert len(one) == len(eq[1]) and "<img" in eq[1]._repr_html_() and eq[1].plot().axes


def test_lambda_family_and_chart_tables_are_the_study_csvs():
    fam = tb.lambda_continuation("viscous", L=3.0, lam_range=(0.6, 1.5))
    frame = fam.to_frame()
    stored = _csv("results/lambda_sweep/lambda_continuation.csv", model="viscous", L="3.0")
    assert len(frame) == len(stored)
    np.testing.assert_allclose(frame["lam"], [float(r["lam"]) for r in stored], atol=1e-9)
    np.testing.assert_allclose(frame["W"], [float(r["W"]) for r in stored], atol=1e-9)

    chart = tb.stability_chart("viscous", lam_range=(0.6, 1.5))
    loci, points = chart  # still the pair it always was
    assert chart.loci is loci and chart.points is points
    frame = chart.to_frame()
    stored = _csv("results/lambda_sweep/stability_chart.csv", model="viscous")
    assert list(frame.columns) == list(stored[0])
    assert len(frame) == len(stored)
    np.testing.assert_allclose(frame["L"], [float(r["L"]) for r in stored], atol=1e-9)
    assert list(frame["locus"]) == [r["locus"] for r in stored]
    assert list(frame["stop_reason"]) == [r["stop_reason"] for r in stored]
    fig = chart.plot()
    assert fig.axes and "<img" in chart._repr_html_()
    assert len(loci[0].to_frame()) == sum(r["locus_id"] == "0" for r in stored) and "<img" in loci[0]._repr_html_()


def test_outcome_row_is_the_atlas_csv_row():
    """One cell of the shipped outcome atlas, recomputed through the API: the same numbers in the same columns."""
    (stored,) = _csv("results/inversion_atlas/outcome_map.csv", model="viscous", lam="0.6", spin="1.0")
    o = tb.outcome("viscous", lam=0.6, spin=1.0, tilt=0.05, eps=0.05, progress=False)
    frame = o.to_frame()
    assert len(frame) == 1
    shared = [c for c in frame.columns if c in stored]
    assert {"final", "theta_final", "t_end", "jellett_end", "settled"} <= set(shared)
    assert frame["final"][0] == stored["final"]
    for col in ("theta_final", "theta_max", "t_end", "jellett_start", "jellett_end"):
        assert frame[col][0] == pytest.approx(float(stored[col]), rel=1e-9, abs=1e-12), col
    assert "<table>" in o._repr_html_() and "theta_final" in o._repr_html_()


def test_outcome_grid_progress_and_display(capsys, monkeypatch):
    grid = tb.outcome_grid("viscous", lam=[0.9, 1.1], spin=[6.0], eps=0.2, progress=True)
    err = capsys.readouterr().err
    assert "outcome grid (viscous)" in err and "2/2" in err  # tqdm's bar on stderr
    assert len(grid.outcomes) == 2 and grid.lam == (0.9, 1.1)
    frame = grid.to_frame()
    assert list(frame["lam"]) == [0.9, 1.1] and set(frame["final"]) <= {"upright", "tilted", "inverted"}
    # the theory's forecast is conservation of Jellett's L; inverting tops lose energy but keep L
    assert all(f in ("upright", "tilted", "inverted") for f in grid.forecasts)
    assert grid.agreement() == np.mean([o.final == f for o, f in zip(grid.outcomes, grid.forecasts)])
    assert "OutcomeGrid('viscous', 2 lam x 1 spin" in repr(grid)
    assert "<img" in grid._repr_html_()
    tb.outcome("viscous", lam=0.9, spin=6.0, eps=0.2, t_max=20.0)  # default: silent outside Jupyter
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("TIPPE_BIF_PROGRESS", "1")
    tb.outcome("viscous", lam=0.9, spin=6.0, eps=0.2, t_max=20.0)
    assert "outcome viscous" in capsys.readouterr().err
    tb.outcome("viscous", lam=0.9, spin=6.0, eps=0.2, t_max=20.0, progress=False)  # asked to be silent
    assert capsys.readouterr().err == ""


def test_to_frame_without_pandas_says_how_to_install(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas":
            raise ImportError("no pandas")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ImportError, match=r"tippe_bif\[frame\]"):
        tb.CurveList().to_frame()
