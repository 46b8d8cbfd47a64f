"""Ctrl-C stops every stage promptly, with the usual message and exit status, and leaves results alone.

The runs are real subprocesses of the command line (and of the Python API for the threshold scan) that get a
real SIGINT at a point where they are busy inside the numerics: the continuation of a stability chart, a
lambda-continuation, the vertical-threshold scans, a validation run.  A KeyboardInterrupt raised inside a
CasADi call comes back as SystemError/RuntimeError, which the numerics catch; the handler of
`tippe_bif.interrupt` must still stop the run within a couple of seconds.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

PROMPT_S = 8.0  # 1-2 s alone, up to ~5 s measured on a 2-core machine running two tests at once: slack for CI

STUDY = textwrap.dedent(
    """\
    name: busy
    top: {{alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}}
    models: [viscous, dry]
    lambdas: [0.9, 1.1]
    lambda_range: {{min: 0.6, max: 1.5, points: 400}}
    compute: [{items}]
    lambda_continuation: {{jellett_L: [1.0, 2.1, 2.6, 3.0]}}
    output: {{formats: [png], dpi: 40}}
    """
)


def _tree_digest(folder: Path) -> str:
    """Digest of every file below folder, except the work-unit cache a run keeps so that a rerun resumes."""
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        if ".busy.cache" in p.parts:
            continue
        h.update(str(p.relative_to(folder)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


def _interrupt_after(
    cmd: list[str], cwd: Path, *, progress_lines: int | None = None, ready_line: str | None = None
) -> tuple[int, float, str]:
    """Run cmd, wait until it says it is computing, and send SIGINT; (exit status, seconds from SIGINT to exit,
    stderr).

    A run of the command line is busy once it has printed `progress_lines` lines "work units k/n" on stderr (one
    at the first unit and one every 10 %: the n-th line lands about (n - 1) tenths into the units); a script
    once it prints `ready_line` on stdout, from inside its loop.  No fixed sleeps: where the signal lands does
    not depend on the machine's speed."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    ready = threading.Event()
    err_lines: list[str] = []

    def read_stdout():
        assert proc.stdout is not None
        for line in proc.stdout:
            if ready_line is not None and line.strip() == ready_line:
                ready.set()

    def read_stderr():
        assert proc.stderr is not None
        seen = 0
        for line in proc.stderr:
            err_lines.append(line)
            if progress_lines is not None and line.startswith("work units "):
                seen += 1
                if seen == progress_lines:
                    ready.set()

    readers = [threading.Thread(target=f, daemon=True) for f in (read_stdout, read_stderr)]
    for r in readers:
        r.start()
    if not ready.wait(timeout=180):
        proc.kill()
        pytest.fail("the run did not report progress within 180 s: " + "".join(err_lines))
    assert proc.poll() is None, "the run ended before the interrupt: make the stage longer"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the run ignored SIGINT for 30 s")
    seconds = time.monotonic() - t0
    for r in readers:
        r.join(timeout=10)
    return proc.returncode, seconds, "".join(err_lines)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("items", "progress_lines"),
    [
        ("stability_chart", 2),  # inside the loci and threshold scans of the chart (816 units, ~40 s in all)
        ("stability_chart", 5),
        ("validation", 2),  # inside CVODES runs of the full equations
    ],
)
def test_cli_stops_promptly_and_keeps_results(tmp_path, items, progress_lines):
    study = tmp_path / "busy.yaml"
    study.write_text(STUDY.format(items=items))
    previous = tmp_path / "out" / "busy"
    previous.mkdir(parents=True)
    (previous / "table.csv").write_text("a,b\n1,2\n")
    before = _tree_digest(tmp_path / "out")
    rc, seconds, err = _interrupt_after(
        [sys.executable, "-m", "tippe_bif.cli", "run", str(study), "--out", str(tmp_path / "out")],
        tmp_path,
        progress_lines=progress_lines,
    )
    assert rc == 130, err
    assert seconds < PROMPT_S, f"stopped {seconds:.1f} s after SIGINT"
    assert "interrupted" in err and "Traceback" not in err
    assert _tree_digest(tmp_path / "out") == before  # old results intact, no partial folder left behind
    cache = tmp_path / "out" / ".busy.cache"  # finished work units only (complete files: no temporaries)
    assert not cache.exists() or all(p.suffix == ".pkl" for p in cache.glob("*"))


@pytest.mark.slow
def test_ctrl_c_in_process_prints_only_the_one_line_message(tmp_path):
    """--workers 1: the SIGINT lands inside CVODES in this process; its internals ("rhs failed: KeyboardInterrupt",
    "the right-hand side routine failed") must not reach the user, only the one-line message."""
    study = tmp_path / "busy.yaml"
    study.write_text(STUDY.format(items="validation"))
    (tmp_path / "out").mkdir()
    rc, seconds, err = _interrupt_after(
        [sys.executable, "-m", "tippe_bif.cli", "run", str(study), "--out", str(tmp_path / "out"), "--workers", "1"],
        tmp_path,
        progress_lines=2,
    )
    assert rc == 130, err
    assert seconds < PROMPT_S
    assert "rhs failed" not in err and "right-hand side" not in err and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == "tippe-bif: interrupted; existing results were left unchanged"


@pytest.mark.slow
def test_api_threshold_loop_stops_promptly(tmp_path):
    script = tmp_path / "loop.py"
    script.write_text(
        textwrap.dedent(
            """\
            import numpy as np
            import tippe_bif as tb
            for i, lam in enumerate(np.linspace(0.6, 1.5, 200)):
                for model in ("viscous", "dry", "contensou"):
                    tb.vertical_thresholds(model, lam=float(lam))
                if i == 2:
                    print("ready", flush=True)  # three rounds done: the loop is running
            """
        )
    )
    rc, seconds, err = _interrupt_after([sys.executable, str(script)], tmp_path, ready_line="ready")
    assert rc in (-signal.SIGINT, 130, 1), err
    assert "KeyboardInterrupt" in err
    assert seconds < PROMPT_S, f"stopped {seconds:.1f} s after SIGINT"


# ---- deterministic checks of the mechanism ---------------------------------------------------


def _swallowing_call():
    """What a CasADi conversion does when SIGINT lands inside it: the KeyboardInterrupt comes back as SystemError."""
    try:
        signal.raise_signal(signal.SIGINT)
    except KeyboardInterrupt:
        raise SystemError("<function DM.__array__> returned a result with an exception set") from None


@pytest.fixture
def sigint_handler():
    """Put SIGINT's handler back as it was after a test that installs one (the test process is shared)."""
    previous = signal.getsignal(signal.SIGINT)
    yield
    signal.signal(signal.SIGINT, previous)
    from tippe_bif.interrupt import clear

    clear()


def test_runner_turns_a_swallowed_interrupt_into_keyboard_interrupt(tmp_path, sigint_handler):
    from tippe_bif.interrupt import install
    from tippe_bif.study import load_study_text, run_study

    install()

    def task_hit_by_ctrl_c(study, model, lam):
        """TEST DOUBLE: a task whose library call swallowed the interrupt and raised something else."""
        _swallowing_call()

    study = load_study_text("name: hit\nmodels: [viscous]\nlambdas: [1.0]\ncompute: [equilibria]\n", "s.yaml")
    out = tmp_path / "out"
    (out / "hit").mkdir(parents=True)
    (out / "hit" / "kept.csv").write_text("x\n1\n")
    before = _tree_digest(out)
    with pytest.raises(KeyboardInterrupt):
        run_study(study, out_dir=out, tasks={"equilibria": task_hit_by_ctrl_c})
    assert _tree_digest(out) == before


def test_continuation_stops_at_the_next_step_after_a_swallowed_interrupt(sigint_handler):
    import casadi as ca
    import numpy as np

    from tippe_bif.interrupt import clear, install
    from tippe_bif.numerics import ContinuationProblem, ContinuationSettings, continue_branch

    install()
    x = ca.SX.sym("x", 2)
    circle = ca.Function("circle", [x], [x[0] ** 2 + x[1] ** 2 - 1])
    problem = ContinuationProblem(circle, None, parameter_index=1, bounds=([-2, -2], [2, 2]))
    settings = ContinuationSettings(initial_step=0.01, max_step=0.01, max_points=100000)
    with pytest.raises(SystemError):
        _swallowing_call()
    try:
        with pytest.raises(KeyboardInterrupt):
            continue_branch(problem, np.array([1.0, 0.0]), settings)
    finally:
        clear()


@pytest.mark.slow
def test_api_lambda_continuation_loop_stops_promptly(tmp_path):
    """A lambda-continuation takes a few tens of milliseconds: a loop of them is interrupted inside the tracer."""
    script = tmp_path / "loop.py"
    script.write_text(
        textwrap.dedent(
            """\
            import numpy as np
            import tippe_bif as tb
            for i, L in enumerate(np.tile(np.linspace(1.0, 4.0, 31), 1000)):
                tb.lambda_continuation("viscous", L=float(L))
                if i == 30:
                    print("ready", flush=True)  # a sweep over L done: the loop is running
            """
        )
    )
    rc, seconds, err = _interrupt_after([sys.executable, str(script)], tmp_path, ready_line="ready")
    assert rc in (-signal.SIGINT, 130, 1), err
    assert "KeyboardInterrupt" in err
    assert seconds < PROMPT_S, f"stopped {seconds:.1f} s after SIGINT"


# ---- the library inside someone else's program -----------------------------------------------


def _run_python(code: str, tmp_path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )


def test_import_leaves_sigint_alone_and_a_caught_ctrl_c_does_not_break_the_next_call(tmp_path):
    """The reproduction of issue 19: import, catch a Ctrl-C in user code, call the library: it must just work."""
    done = _run_python(
        """\
        import signal
        import tippe_bif as tb
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler, signal.getsignal(signal.SIGINT)
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            pass
        eq = tb.equilibrium_branches("viscous", lam=0.9)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        print("ok", len(eq), sum(len(b.W) for b in eq))
        """,
        tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("ok ") and int(done.stdout.split()[2]) > 10, done.stdout


def test_an_interrupted_call_leaves_no_state_behind(tmp_path):
    """A SIGINT landing inside a long call stops it; caught by the user, it leaves the default handler and no
    pending flag, and the next call runs to its end with the same result as in a fresh process."""
    done = _run_python(
        """\
        import os, signal, threading
        import tippe_bif as tb
        from tippe_bif.interrupt import interrupt_pending
        fresh = tb.equilibrium_branches("viscous", lam=0.9)
        timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        try:
            for _ in range(100000):
                tb.lambda_continuation("viscous", L=3.0)
            raise SystemExit("the loop was not interrupted")
        except KeyboardInterrupt:
            pass
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        assert not interrupt_pending()
        again = tb.equilibrium_branches("viscous", lam=0.9)
        assert [b.W.tolist() for b in again] == [b.W.tolist() for b in fresh]
        print("ok")
        """,
        tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_a_swallowed_interrupt_surfaces_when_the_call_returns(sigint_handler):
    """An interrupt swallowed by a library call that no check saw is raised on the way out, not lost, and the
    handler of the call is gone afterwards."""
    from tippe_bif.interrupt import honour_interrupts, interrupt_pending

    signal.signal(signal.SIGINT, signal.default_int_handler)
    with pytest.raises(KeyboardInterrupt):
        with honour_interrupts():
            with pytest.raises(SystemError):
                _swallowing_call()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert not interrupt_pending()


def test_a_handler_of_the_users_own_is_left_alone(sigint_handler):
    from tippe_bif.interrupt import honour_interrupts

    def users_handler(signum, frame):
        """TEST DOUBLE: the program's own Ctrl-C handler."""

    signal.signal(signal.SIGINT, users_handler)
    with honour_interrupts():
        assert signal.getsignal(signal.SIGINT) is users_handler
    assert signal.getsignal(signal.SIGINT) is users_handler
