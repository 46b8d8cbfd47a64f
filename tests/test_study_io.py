"""Atomic writers and the deterministic CSV format."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from tippe_bif.study import OutputFolderError
from tippe_bif.study.io import (
    csv_text,
    prepare_output_root,
    save_figure_atomic,
    write_bytes_atomic,
    write_csv_atomic,
    write_run_record,
    write_text_atomic,
)


def test_text_and_bytes_roundtrip(tmp_path):
    write_text_atomic(tmp_path / "a.txt", "héllo\n")
    write_bytes_atomic(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "a.txt").read_text(encoding="utf-8") == "héllo\n"
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.bin"]


def test_failed_replace_keeps_old_file_and_leaves_no_temp(tmp_path, monkeypatch):
    target = tmp_path / "r.csv"
    target.write_text("old")

    def broken_replace(src, dst):
        raise OSError("disk on fire (test double)")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError):
        write_text_atomic(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["r.csv"]


def test_csv_is_tidy_and_deterministic(tmp_path):
    rows = [
        {"W": np.float64(0.1) + np.float64(0.2), "stable": np.bool_(True), "n": np.int64(3)},
        {"W": float("nan"), "stable": False, "label": "a,b"},
    ]
    text = csv_text(rows)
    assert text == 'W,stable,n,label\n0.30000000000000004,true,3,\nnan,false,,"a,b"\n'
    write_csv_atomic(tmp_path / "t.csv", rows, columns=["label", "W"])
    assert (tmp_path / "t.csv").read_text() == 'label,W\n,0.30000000000000004\n"a,b",nan\n'


def test_figure_saved_atomically_in_both_formats(tmp_path):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 2))
    fig.add_subplot().plot([0, 1], [1, 0])
    save_figure_atomic(fig, tmp_path / "f.png", dpi=50)
    save_figure_atomic(fig, tmp_path / "f.pdf")
    assert (tmp_path / "f.png").read_bytes().startswith(b"\x89PNG")
    assert (tmp_path / "f.pdf").read_bytes().startswith(b"%PDF")
    first = (tmp_path / "f.pdf").read_bytes()
    save_figure_atomic(fig, tmp_path / "f.pdf")
    assert (tmp_path / "f.pdf").read_bytes() == first  # no creation date in the PDF
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.pdf", "f.png"]


def test_run_record(tmp_path):
    write_run_record(tmp_path / "run.json", study={"name": "x"}, timings=[{"task": "t", "seconds": 1.5}])
    rec = json.loads((tmp_path / "run.json").read_text())
    assert rec["study"] == {"name": "x"} and "timings" not in rec and "platform" not in rec
    assert {"tippe_bif", "casadi", "numpy", "scipy", "python"} <= set(rec["versions"])
    volatile = json.loads((tmp_path / "timings.json").read_text())  # what changes from run to run, kept apart
    assert volatile["timings"][0]["seconds"] == 1.5 and "platform" in volatile


def test_prepare_output_root(tmp_path):
    assert prepare_output_root(tmp_path / "new" / "deep").is_dir()
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputFolderError, match="not a folder"):
        prepare_output_root(tmp_path / "f")
    with pytest.raises(OutputFolderError, match="cannot create"):
        prepare_output_root(tmp_path / "f" / "sub")


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only folders")
def test_read_only_output_root(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(OutputFolderError, match="not writable"):
            prepare_output_root(ro)
    finally:
        ro.chmod(0o700)
