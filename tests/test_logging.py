"""Logging: nothing configured at import, -v/-vv on the command line, each fast-path fallback logged once.

The fallbacks are provoked from outside (no compiler on PATH, a Function whose expansion fails); the trace of the
continuation is read from a real run of the smoke study.
"""

from __future__ import annotations

import logging
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tippe_bif import compiled, logs
from tippe_bif.numerics import kernels

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def fresh_once(monkeypatch):
    """Forget which messages were already logged once in this process."""
    monkeypatch.setattr(logs, "_seen", set())


def test_import_configures_no_logging():
    code = textwrap.dedent(
        """\
        import logging
        import tippe_bif
        tippe_bif.vertical_thresholds("viscous", lam=1.1)
        pkg = logging.getLogger("tippe_bif")
        assert all(isinstance(h, logging.NullHandler) for h in pkg.handlers), pkg.handlers
        assert pkg.level == logging.NOTSET and not logging.getLogger().handlers
        print("ok")
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr
    assert done.stderr == ""


def test_no_compiler_is_logged_once(monkeypatch, fresh_once, caplog):
    monkeypatch.setenv("CC", "")
    monkeypatch.setattr(compiled.shutil, "which", lambda name: None)
    with caplog.at_level(logging.INFO, logger="tippe_bif"):
        assert compiled._compiler() is None
        assert compiled._compiler() is None
    records = [r for r in caplog.records if r.name == "tippe_bif.compiled"]
    assert len(records) == 1 and "no C compiler" in records[0].getMessage()


class _NotExpandable:
    """TEST DOUBLE: a CasADi Function whose graph does not expand to SX (CasADi raises RuntimeError then)."""

    def name(self):
        return "not_expandable"

    def is_a(self, kind):
        return False

    def expand(self):
        raise RuntimeError("'expand' not defined for this node")


def test_lean_function_keeps_a_function_that_does_not_expand_and_says_so_once(fresh_once, caplog):
    fn = _NotExpandable()
    with caplog.at_level(logging.INFO, logger="tippe_bif"):
        assert kernels.lean_function(fn) is fn
        assert kernels.as_sx(fn) is None
        assert kernels.lean_function(fn) is fn
    messages = [r.getMessage() for r in caplog.records if r.name == "tippe_bif.numerics.kernels"]
    assert len(messages) == 2 and all("not_expandable does not expand" in m for m in messages)


def test_an_unexpected_expansion_error_is_not_swallowed():
    class Broken(_NotExpandable):
        """TEST DOUBLE: a bug (not CasADi's 'does not expand') inside the expansion."""

        def expand(self):
            raise TypeError("a bug")

    with pytest.raises(TypeError):
        kernels.lean_function(Broken())


@pytest.mark.parametrize(("flags", "info", "debug"), [([], False, False), (["-v"], True, False), (["-vv"], True, True)])
def test_cli_verbosity(tmp_path, flags, info, debug):
    done = subprocess.run(
        [sys.executable, "-m", "tippe_bif.cli", "run", str(ROOT / "studies" / "smoke.yaml"), "--out", str(tmp_path)]
        + ["--workers", "1", "--quiet", *flags],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert ("INFO tippe_bif.study.runner: smoke: 2 calls" in done.stderr) == info
    assert ("DEBUG tippe_bif.numerics.tracer: forward direction:" in done.stderr) == debug
    if debug:  # a trace of the corrector: rejected steps and step-size changes
        assert "rejected" in done.stderr and "Newton iterations, step" in done.stderr
