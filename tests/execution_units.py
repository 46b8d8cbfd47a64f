"""Work units for the execution-layer tests (a module of their own so that worker processes can import them).

TEST DOUBLES: tiny pure functions standing in for the physics; never used outside the tests.
"""

from __future__ import annotations

import os
import time
from pathlib import Path


def power(x: float, n: int = 2) -> float:
    """x**n, an exact function of the inputs."""
    return float(x) ** n


def slow_power(x: float, delay: float, marks: str | None = None) -> float:
    """x**2 after `delay` seconds; writes <marks>/<x>.pid on start, so a test can see which units ran."""
    if marks:
        Path(marks, f"{x!r}.pid").write_text(str(os.getpid()))
    time.sleep(delay)
    return float(x) ** 2


def fails(x: float) -> float:
    raise ArithmeticError(f"no result at x={x}")


def dies_once(x: float, marker: str, signum: int = 9) -> float:
    """x**2, but the first call (no file `marker` yet) creates the marker and kills its own process with `signum`:
    a worker lost to the OOM killer or a segfault mid-unit."""
    if not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os.kill(os.getpid(), signum)
        time.sleep(10)  # (the signal is delivered at once; never reached)
    return float(x) ** 2


def always_dies(x: float) -> float:
    """Kills its own process every time (SIGKILL)."""
    os.kill(os.getpid(), 9)
    time.sleep(10)
    return float(x)
