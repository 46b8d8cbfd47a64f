"""Benchmark: `stability_chart` against one lam-continuation of the rolling family, in the same process.

Goal of issue 10: a chart (BP0, BPpi, LP and HB loci with their codimension-2 points over lam in [0.6, 1.5])
costs at most 20 times one lam-continuation at fixed L (both pieces, LP and BP located; L = 2.1, the family of
studies/lambda_sweep.yaml with two folds).  Best of interleaved runs after one warm-up call of each (the CasADi
Functions are built once per process, as in a study).
"""

from __future__ import annotations

import tippe_bif as tb
from timing import best_times

ALPHA, MU, RHO, LAM_RANGE = 0.2, 2.25, 0.07, (0.6, 1.5)


def main():
    for model in ("viscous", "dry"):

        def chart(model=model):
            return tb.stability_chart(model, lam_range=LAM_RANGE, alpha=ALPHA, mu=MU, rho=RHO)

        def family(model=model):
            return tb.lambda_continuation(model, L=2.1, lam_range=LAM_RANGE, alpha=ALPHA, mu=MU, rho=RHO)

        loci, points = chart()
        family()
        t_chart, t_family = best_times([chart, family])
        labels = ", ".join(sorted({lc.label for lc in loci}))
        print(
            f"{model:8s} stability_chart {t_chart:.3f} s ({len(loci)} loci: {labels}; {len(points)} codim-2 points), "
            f"lambda_continuation at L = 2.1 {t_family * 1e3:.1f} ms, ratio chart / family = {t_chart / t_family:.1f}"
        )


if __name__ == "__main__":
    main()
