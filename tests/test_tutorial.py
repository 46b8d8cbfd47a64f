"""docs/tutorial.ipynb runs from top to bottom (nbclient, a fresh kernel), so that it cannot rot; its printed
thresholds are the README's (301 and 935 rpm for the desk top), every result displays itself as HTML and the long
call shows its progress bar."""

from __future__ import annotations

import pytest

from test_study_helpers import REPO

NOTEBOOK = REPO / "docs" / "tutorial.ipynb"


def test_the_tutorial_runs():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), "commit the tutorial without outputs"
    nbclient.NotebookClient(
        nb, timeout=240, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOK.parent)}}
    ).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream" and o.name == "stdout")
    assert "{'upright': 301, 'inverted': 935} rpm" in text
    bars = "".join(o.get("text", "") for o in outputs if o.output_type == "stream" and o.name == "stderr")
    assert "outcome grid (viscous)" in bars and "6/6" in bars  # in Jupyter the bar is on by default
    html = [o for o in outputs if o.output_type == "execute_result" and "text/html" in o.get("data", {})]
    assert len(html) >= 5  # curves, tables, the chart, the outcome grid
    assert any("image/png" in o.get("data", {}) for o in outputs)  # the phase portrait
