"""`tippe-bif validate` / `run` on bad input, through a real subprocess.

Each bad input must give exit status 2, exactly one line on stderr naming the file (and the key,
when there is one), no traceback, and leave a pre-existing results folder byte-identical.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from test_study_helpers import REPO, STUDIES, run_cli, snapshot

VALID = "name: victim\nmodels: [dry]\nlambdas: [0.9]\ncompute: [equilibria]\n"

# (id, file content, text the one-line message must contain besides the file name)
BAD_CONTENT = [
    ("yaml-syntax", "name: victim\nlambdas: [0.9\ntop: {alpha: 0.2}\n", r":\d+:\d+: YAML syntax error"),
    ("yaml-tab", "name: victim\n\tlambdas: [1]\n", r":\d+:\d+: YAML syntax error"),
    ("duplicate-key", "name: victim\nlambdas: [1]\nlambdas: [2]\n", r":3:1: YAML syntax error: duplicate key"),
    ("unknown-key", VALID + "top: {alpah: 0.3}\n", r": top\.alpah: unknown key 'alpah' \(did you mean 'alpha'\?\)"),
    ("unknown-top-key", VALID + "numerix: {}\n", r": numerix: unknown key 'numerix' \(did you mean 'numerics'\?\)"),
    ("wrong-type", VALID + "top: {mu: heavy}\n", r": top\.mu: expected a number; got 'heavy'"),
    ("wrong-type-list", "name: victim\nlambdas: 0.9\n", r": lambdas: expected a list; got 0\.9"),
    ("alpha-ge-1", VALID + "top: {alpha: 1.0}\n", r": top\.alpha: must be in \(0, 1\); got 1\.0"),
    ("alpha-gt-1", VALID + "top: {alpha: 1.5}\n", r": top\.alpha: must be in \(0, 1\); got 1\.5"),
    ("alpha-le-0", VALID + "top: {alpha: 0}\n", r": top\.alpha: must be in \(0, 1\); got 0"),
    ("mu-le-0", VALID + "top: {mu: -2}\n", r": top\.mu: must be in \(0, inf\); got -2"),
    ("rho-ge-1", VALID + "top: {rho: 1}\n", r": top\.rho: must be in \[0, 1\); got 1"),
    ("rho-lt-0", VALID + "top: {rho: -0.01}\n", r": top\.rho: must be in \[0, 1\); got -0\.01"),
    ("eps-lt-0", VALID + "top: {eps: -1.0e-3}\n", r": top\.eps: must be in \[0, inf\); got -0\.001"),
    ("lam-le-0", "name: victim\nlambdas: [0.9, 0]\n", r": lambdas\[1\]: must be in \(0, 2\]; got 0"),
    ("lam-negative", "name: victim\nlambdas: [-1]\n", r": lambdas\[0\]: must be in \(0, 2\]; got -1"),
    ("lam-gt-2", "name: victim\nlambdas: [2.01]\n", r": lambdas\[0\]: must be in \(0, 2\]; got 2\.01"),
    ("lam-range-0", "name: victim\nlambda_range: {min: 0, max: 1}\n", r": lambda_range\.min: must be in \(0, 2\]"),
    (
        "unknown-model",
        "name: victim\nlambdas: [1]\nmodels: [coulomb]\n",
        r": models\[0\]: unknown model 'coulomb'; allowed: viscous, dry, contensou",
    ),
    ("empty-file", "", r": the file is empty"),
    ("not-a-mapping", "- 1\n- 2\n", r": the top level must be a mapping"),
    ("bad-utf8", b"name: \xff\xfe\n", r": not UTF-8 text"),
]


@pytest.fixture
def workspace(tmp_path):
    """A working folder with a pre-existing results/victim/ whose bytes must survive."""
    results = tmp_path / "results" / "victim"
    results.mkdir(parents=True)
    (results / "equilibria.csv").write_text("model,lam,W\nold,1.0,2.0\n")
    (results / "run.json").write_text("{}\n")
    return tmp_path


def _assert_one_line_error(proc, file_label: str, pattern: str):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert lines[0].startswith(file_label), lines[0]
    assert re.search(pattern, lines[0]), lines[0]
    assert proc.stdout == ""


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize("case_id, content, pattern", BAD_CONTENT, ids=[c[0] for c in BAD_CONTENT])
def test_bad_study_file(workspace, command, case_id, content, pattern):
    path = workspace / "studies" / f"{case_id}.yaml"
    path.parent.mkdir()
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    before = snapshot(workspace / "results")
    args = [command, f"studies/{case_id}.yaml"] + (["--out", "results"] if command == "run" else [])
    proc = run_cli(*args, cwd=workspace)
    _assert_one_line_error(proc, f"studies/{case_id}.yaml", pattern)
    assert snapshot(workspace / "results") == before


@pytest.mark.parametrize("command", ["validate", "run"])
def test_missing_file_and_directory(workspace, command):
    before = snapshot(workspace / "results")
    proc = run_cli(command, "studies/nope.yaml", cwd=workspace)
    _assert_one_line_error(proc, "studies/nope.yaml", r": file not found$")
    (workspace / "adir.yaml").mkdir()
    proc = run_cli(command, "adir.yaml", cwd=workspace)
    _assert_one_line_error(proc, "adir.yaml", r": is a directory")
    assert snapshot(workspace / "results") == before


def test_unwritable_output_folder(workspace):
    (workspace / "study.yaml").write_text(VALID)
    (workspace / "blocker").write_text("not a folder")
    before = snapshot(workspace)
    for out in ("blocker", "blocker/sub"):
        proc = run_cli("run", "study.yaml", "--out", out, cwd=workspace)
        _assert_one_line_error(proc, "blocker", r"output folder|cannot create")
    # the same through output.folder in the study file
    (workspace / "study2.yaml").write_text(VALID + "output: {folder: blocker/x}\n")
    before = snapshot(workspace)
    proc = run_cli("run", "study2.yaml", cwd=workspace)
    _assert_one_line_error(proc, "blocker/x", r"cannot create the output folder")
    assert snapshot(workspace) == before


def test_results_path_taken_by_a_file(workspace):
    (workspace / "study.yaml").write_text(VALID.replace("victim", "taken"))
    (workspace / "results" / "taken").write_text("a file")
    before = snapshot(workspace)
    proc = run_cli("run", "study.yaml", cwd=workspace)
    _assert_one_line_error(proc, str(Path("results") / "taken"), r"not a folder")
    assert snapshot(workspace) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only folders")
def test_read_only_output_folder(workspace):
    (workspace / "study.yaml").write_text(VALID)
    ro = workspace / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        proc = run_cli("run", "study.yaml", "--out", "ro", cwd=workspace)
        _assert_one_line_error(proc, "ro", r"not writable")
    finally:
        ro.chmod(0o700)


def test_debug_shows_the_traceback(workspace):
    (workspace / "bad.yaml").write_text(VALID + "top: {alpha: 2}\n")
    proc = run_cli("validate", "bad.yaml", "--debug", cwd=workspace)
    assert proc.returncode == 2
    assert "Traceback" in proc.stderr
    assert proc.stderr.rstrip().splitlines()[-1].startswith("bad.yaml: top.alpha: must be in (0, 1)")


@pytest.mark.parametrize("path", sorted(STUDIES.glob("*.yaml")), ids=lambda p: p.name)
def test_validate_shipped_studies(path):
    proc = run_cli("validate", path.relative_to(REPO), cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"{path.relative_to(REPO)}: ok; study '{path.stem}'")
    assert proc.stderr == ""
