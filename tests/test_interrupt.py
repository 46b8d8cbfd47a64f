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


def _interrupt_after(cmd: list[str], delay: float, cwd: Path, started: Path | None = None) -> tuple[int, float, str]:
    """Run cmd, wait until it has started computing (a `.<name>.partial-*` folder in `started`, if given),
    then `delay` seconds more, and send SIGINT; (exit status, seconds from SIGINT to exit, stderr)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    t_wait = time.monotonic()
    while started is not None and not any(p.name.startswith(".busy.partial") for p in started.iterdir()):
        assert proc.poll() is None and time.monotonic() - t_wait < 120, "the run did not start"
        time.sleep(0.05)
    time.sleep(delay)
    assert proc.poll() is None, "the run ended before the interrupt: make the stage longer"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        _out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the run ignored SIGINT for 30 s")
    return proc.returncode, time.monotonic() - t0, err


@pytest.mark.slow
@pytest.mark.parametrize(
    ("items", "delay"),
    [
        ("stability_chart", 4.0),  # inside the loci and threshold scans of the chart (~25 s in all)
        ("stability_chart", 9.0),
        ("validation", 5.0),  # inside CVODES runs of the full equations
    ],
)
def test_cli_stops_promptly_and_keeps_results(tmp_path, items, delay):
    study = tmp_path / "busy.yaml"
    study.write_text(STUDY.format(items=items))
    previous = tmp_path / "out" / "busy"
    previous.mkdir(parents=True)
    (previous / "table.csv").write_text("a,b\n1,2\n")
    before = _tree_digest(tmp_path / "out")
    rc, seconds, err = _interrupt_after(
        [sys.executable, "-m", "tippe_bif.cli", "run", str(study), "--out", str(tmp_path / "out")],
        delay,
        tmp_path,
        started=tmp_path / "out",
    )
    assert rc == 130, err
    assert seconds < PROMPT_S, f"stopped {seconds:.1f} s after SIGINT"
    assert "interrupted" in err and "Traceback" not in err
    assert _tree_digest(tmp_path / "out") == before  # old results intact, no partial folder left behind
    cache = tmp_path / "out" / ".busy.cache"  # finished work units only (complete files: no temporaries)
    assert not cache.exists() or all(p.suffix == ".pkl" for p in cache.glob("*"))


@pytest.mark.slow
def test_api_threshold_loop_stops_promptly(tmp_path):
    script = tmp_path / "loop.py"
    script.write_text(
        textwrap.dedent(
            """\
            import numpy as np
            import tippe_bif as tb
            print("ready", flush=True)
            for lam in np.linspace(0.6, 1.5, 200):
                for model in ("viscous", "dry", "contensou"):
                    tb.vertical_thresholds(model, lam=float(lam))
            """
        )
    )
    rc, seconds, err = _interrupt_after([sys.executable, str(script)], 6.0, tmp_path)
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


def test_runner_turns_a_swallowed_interrupt_into_keyboard_interrupt(tmp_path):
    from tippe_bif.interrupt import install
    from tippe_bif.study import TaskSpec, load_study_text, run_study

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
        run_study(study, out_dir=out, tasks={"equilibria": TaskSpec(task_hit_by_ctrl_c, "model_lambda")})
    assert _tree_digest(out) == before


def test_continuation_stops_at_the_next_step_after_a_swallowed_interrupt():
    import casadi as ca
    import numpy as np

    from tippe_bif.continuation import ContinuationProblem, ContinuationSettings, continue_branch
    from tippe_bif.interrupt import clear, install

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
            print("ready", flush=True)
            for L in np.tile(np.linspace(1.0, 4.0, 31), 1000):
                tb.lambda_continuation("viscous", L=float(L))
            """
        )
    )
    rc, seconds, err = _interrupt_after([sys.executable, str(script)], 4.0, tmp_path)
    assert rc in (-signal.SIGINT, 130, 1), err
    assert "KeyboardInterrupt" in err
    assert seconds < PROMPT_S, f"stopped {seconds:.1f} s after SIGINT"
