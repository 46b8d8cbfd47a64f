"""Timing helper shared by the benchmarks: best-of interleaved runs, robust on a shared machine."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np


def best_times(fns: Sequence[Callable[[], object]], repeats: int = 5) -> list[float]:
    """Smallest wall time of each function over `repeats` interleaved runs (each round runs every function once,
    so a burst of load on the machine hits all of them alike)."""
    best = [np.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best
