"""The command line in-process: help, version, argument errors, and `run` with fake tasks.

The `fake_*` tasks are TEST DOUBLES injected in place of the physics registry.
"""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

import tippe_bif
from test_study_helpers import run_cli, snapshot
from tippe_bif import cli
from tippe_bif.model.parameters import ParameterError
from tippe_bif.study import TaskOutput, runner

STUDY = "name: clirun\nmodels: [viscous, dry]\nlambdas: [0.6, 1.5]\ncompute: [equilibria]\noutput: {formats: [png]}\n"


def fake_equilibria(study, model, lam):
    """TEST DOUBLE: one deterministic row per call."""
    return TaskOutput({"equilibria": [{"W": lam / 3.0, "theta": 1.0, "stable": True}]})


def fake_bad_parameter(study, model, lam):
    """TEST DOUBLE: the physics layer rejecting a parameter."""
    raise ParameterError("lam = 1.5 is outside the allowed range (test double)")


def fake_crash(study, model, lam):
    """TEST DOUBLE: an unexpected failure inside a task."""
    raise RuntimeError("singular Jacobian (test double)")


@pytest.fixture
def study_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.yaml").write_text(STUDY)
    return "s.yaml"


def test_help_and_version():
    proc = run_cli("--help")
    assert proc.returncode == 0 and "run" in proc.stdout and "validate" in proc.stdout
    proc = run_cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"tippe-bif {tippe_bif.__version__}"
    proc = run_cli("run", "--help")
    assert proc.returncode == 0 and "--out" in proc.stdout and "--quiet" in proc.stdout and "--debug" in proc.stdout


def test_console_script_is_installed():
    exe = shutil.which("tippe-bif") or str(__import__("pathlib").Path(sys.executable).with_name("tippe-bif"))
    proc = subprocess.run([exe, "--version"], capture_output=True, text=True)
    assert proc.returncode == 0 and tippe_bif.__version__ in proc.stdout


def test_usage_errors_exit_2():
    assert run_cli().returncode == 2
    assert run_cli("frobnicate").returncode == 2
    assert run_cli("run").returncode == 2


def test_run_with_fake_tasks(study_file, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(runner, "TASKS", {"equilibria": fake_equilibria})
    assert cli.main(["run", study_file]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("tippe-bif: wrote results/clirun (4 tasks")
    # one plain line per task with its time, on stderr and in run.log
    assert err.splitlines()[0].startswith("[1/4] equilibria (viscous, lam=0.6) done in ")
    log = (tmp_path / "results" / "clirun" / "run.log").read_text()
    assert "[4/4] equilibria (dry, lam=1.5) done in " in log
    csv = (tmp_path / "results" / "clirun" / "equilibria.csv").read_text()
    assert csv.splitlines() == [
        "model,lam,W,theta,stable",
        "viscous,0.6,0.19999999999999998,1.0,true",
        "viscous,1.5,0.5,1.0,true",
        "dry,0.6,0.19999999999999998,1.0,true",
        "dry,1.5,0.5,1.0,true",
    ]
    assert cli.main(["run", study_file, "--quiet", "--out", "elsewhere"]) == 0
    assert capsys.readouterr() == ("", "")
    assert (tmp_path / "elsewhere" / "clirun" / "equilibria.csv").read_text() == csv


def test_progress_on_a_tty(study_file, monkeypatch, capsys):
    monkeypatch.setattr(runner, "TASKS", {"equilibria": fake_equilibria})
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert cli.main(["run", study_file]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("[1/4] equilibria (viscous, lam=0.6) done") and err[-1].startswith(
        "[4/4] equilibria (dry, lam=1.5) done"
    )


def test_parameter_error_in_a_task_is_bad_input(study_file, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(runner, "TASKS", {"equilibria": fake_equilibria})
    assert cli.main(["run", study_file, "--quiet"]) == 0
    before = snapshot(tmp_path / "results")
    monkeypatch.setattr(runner, "TASKS", {"equilibria": fake_bad_parameter})
    assert cli.main(["run", study_file]) == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and err.startswith("s.yaml: equilibria (viscous, lam=0.6): lam = 1.5")
    assert snapshot(tmp_path / "results") == before


def test_crashing_task_exits_1_without_traceback(study_file, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(runner, "TASKS", {"equilibria": fake_equilibria})
    assert cli.main(["run", study_file, "--quiet"]) == 0
    before = snapshot(tmp_path / "results")
    monkeypatch.setattr(runner, "TASKS", {"equilibria": fake_crash})
    assert cli.main(["run", study_file]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "RuntimeError: singular Jacobian" in err and "--debug" in err
    assert snapshot(tmp_path / "results") == before
    assert cli.main(["run", study_file, "--debug"]) == 1
    assert "Traceback" in capsys.readouterr().err


class _Stream:
    """TEST DOUBLE of stderr: records what is written; isatty as given."""

    def __init__(self, tty):
        self.tty, self.text = tty, ""

    def isatty(self):
        return self.tty

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def _unit_events(total=40):
    from tippe_bif.study import ProgressEvent

    return [
        ProgressEvent(k, total, f"unit {k}", None, None, "units", 0.5 * k, 0.5 * (total - k))
        for k in range(1, total + 1)
    ]


def test_progress_bar_with_eta_on_a_terminal_plain_lines_otherwise():
    from tippe_bif.study import ProgressEvent

    tty = _Stream(True)
    progress = cli._Progress(tty)
    for ev in _unit_events():
        progress(ev)
    progress(ProgressEvent(1, 1, "equilibria", "dry", 0.9, "done", 2.5))
    frames = tty.text.split("\r")
    assert len(frames) == 41 and "ETA 19.5 s" in frames[1] and "[#" in frames[-1]
    assert tty.text.endswith("\n[1/1] equilibria (dry, lam=0.9) done in 2.50 s\n")  # the bar ends its line first
    plain = _Stream(False)
    progress = cli._Progress(plain)
    for ev in _unit_events():
        progress(ev)
    lines = plain.text.splitlines()
    assert "\r" not in plain.text and "\x1b" not in plain.text
    assert len(lines) == 11 and lines[0].startswith("work units 1/40 (0.5 s, ETA 19.5 s)")  # every 10 %
