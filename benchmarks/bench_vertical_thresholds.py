"""Benchmark: `vertical_thresholds` (one mapped scan, then brentq) against the scan done one spin at a time.

The baseline is the same threshold search with its 241-point sign scan evaluated by `growth_rate` point by point
(one CasADi call, one eigenvalue problem and six polishes per spin), as the analysis did before; both must give
the same thresholds to the last bit.  For viscous and dry the thresholds are also checked against the closed form
where the rolling family meets the vertical.
"""

from __future__ import annotations

import time

import numpy as np

from tippe_bif.analysis import vertical
from tippe_bif.analysis.vertical import rolling_family_vertical_spins, vertical_thresholds

LAMS = np.linspace(0.6, 1.5, 7)
MODELS = ("viscous", "dry", "contensou")


def _pointwise_scan(model, spins, **kw):
    return np.array([vertical.growth_rate(model, n, **kw) for n in spins])


def run_all(pointwise: bool) -> dict:
    saved = vertical.growth_rates
    if pointwise:
        vertical.growth_rates = _pointwise_scan  # type: ignore[assignment]
    try:
        return {(m, float(lam)): vertical_thresholds(m, lam=float(lam)) for m in MODELS for lam in LAMS}
    finally:
        vertical.growth_rates = saved


def main() -> None:
    run_all(False)  # builds the Functions once
    best = {True: np.inf, False: np.inf}
    results = {}
    for _ in range(2):
        for pointwise in (True, False):
            t0 = time.perf_counter()
            results[pointwise] = run_all(pointwise)
            best[pointwise] = min(best[pointwise], time.perf_counter() - t0)
    assert results[True] == results[False], "mapped scan changed a threshold"
    worst = 0.0
    for (model, lam), th in results[False].items():
        if model == "contensou":
            continue
        closed = rolling_family_vertical_spins(lam)
        for state in ("upright", "inverted"):
            if closed[state] is not None:
                worst = max(worst, abs(th[state] - closed[state][0]))
    print(
        f"{len(results[False])} (model, lam) pairs, both states; thresholds identical, closed form within {worst:.1e}"
    )
    print(f"mapped scan: {best[False]:.2f} s   one spin at a time: {best[True]:.2f} s")
    print(f"ratio mapped / pointwise = {best[False] / best[True]:.3f}")


if __name__ == "__main__":
    main()
