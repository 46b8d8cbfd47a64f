"""Benchmark: exact Coulomb stick-slip against the regularised dry law, on the same runs, in one process.

Two runs of the full Newton-Euler motion at the atlas's tolerances (rtol 1e-9, atol 1e-10): the launch of the
issue-18 atlas cell (lam = 0.6, spin 8.2, tilt 0.05, eps 0.05: a slide of 1.2 time units, then rolling) over 300
time units, and the slip-stick sequence of tests/test_stick_slip.py (lam = 0.6, spin 8.2, tilt 0.3 rolling launch,
eps = 0.062: six phases in 2 time units).  The baseline is `simulate_newton_euler` with delta = 1e-6 (the law the
atlas used before), the candidate the same call with delta = None (exact).  Prints both times and the ratio.
Run: python benchmarks/bench_stick_slip.py
"""

from __future__ import annotations

import numpy as np

from timing import best_times
from tippe_bif.analysis.inversion import initial_state
from tippe_bif.analysis.simulation import simulate_newton_euler
from tippe_bif.analysis.sticking import rolling_launch
from tippe_bif.model.parameters import TopParameters

RTOL, ATOL = 1e-9, 1e-10


def main() -> None:
    cell = TopParameters(lam=0.6, eps=0.05)
    x_cell, grid_cell = initial_state(8.2, 0.05), np.linspace(0.0, 300.0, 3001)
    seq = TopParameters(lam=0.6, eps=0.062)
    x_seq, grid_seq = rolling_launch(8.2, 0.3, TopParameters(lam=0.6, eps=1.0)), np.linspace(0.0, 2.0, 401)
    for label, params, x0, grid in (("atlas cell", cell, x_cell, grid_cell), ("stick-slip", seq, x_seq, grid_seq)):
        exact = simulate_newton_euler("dry", x0, params, grid, rtol=RTOL, atol=ATOL)
        regularised, stick_slip = best_times(
            [
                lambda p=params, x=x0, g=grid: simulate_newton_euler("dry", x, p, g, delta=1e-6, rtol=RTOL, atol=ATOL),
                lambda p=params, x=x0, g=grid: simulate_newton_euler("dry", x, p, g, rtol=RTOL, atol=ATOL),
            ],
            repeats=3,
        )
        print(
            f"{label}: regularised (delta = 1e-6) {regularised:.3f} s, exact stick-slip {stick_slip:.3f} s "
            f"({len(exact.phases)} phases): ratio exact/regularised = {stick_slip / regularised:.2f}"
        )


if __name__ == "__main__":
    main()
