"""Benchmark: the paper's curves (3 models x 4 lam) by continuation against a dense grid plus contouring.

For every (model, lam) the nutation boundaries are traced by `nutation_boundaries` (pseudo-arclength) and,
as the baseline, extracted as the zero contour of the same function sampled on an N x N grid (contourpy,
linear interpolation).  Accuracy is measured the same way for both: each reported point is projected onto
the true curve by Newton's method along the gradient, and the largest projection distance is reported.
The grid's error falls like h^2, so the script also prints the N a grid would need to match the
continuation's accuracy (extrapolated from the two grids), and the time it would take at the measured
cost per point.  Everything runs in this one process.
"""

import time

import casadi as ca
import contourpy
import numpy as np

import tippe_bif as tb
from tippe_bif.analysis.slow_functions import slow_functions
from tippe_bif.model.averaged import evaluate_field

ALPHA, MU, RHO = 0.2, 2.25, 0.07
W0, W1, T0, T1 = tb.DEFAULT_WINDOW


def projection_error(sf, points):
    """Largest distance from the points to the curve growth_scaled = 0 (Newton along the gradient)."""
    z = ca.SX.sym("z", 2)
    f = sf["growth_scaled"](z)
    fg = ca.Function("fg", [z], [f, ca.gradient(f, z)])
    worst = 0.0
    for p in points:
        q = np.array(p, dtype=float)
        for _ in range(8):
            val, grad = (np.array(v).ravel() for v in fg(q))
            g2 = float(grad @ grad)
            if not np.isfinite(val[0]) or g2 == 0:
                break
            q = q - val[0] * grad / g2
        if np.all(np.isfinite(q)):
            worst = max(worst, float(np.linalg.norm(q - p)))
    return worst


def contour_points(model, lam, n):
    W, T = np.meshgrid(np.linspace(W0, W1, n), np.linspace(T0, T1, n))
    sf = slow_functions(model, lam=lam, alpha=ALPHA, mu=MU, rho=RHO)
    r = evaluate_field(model, W, T, [lam, ALPHA, MU, RHO])
    # the same pole-free function the continuation traces
    scaled = r["c_paper"] * (r["omega0"] ** 2 * (1 + MU * ALPHA**2 * np.sin(T) ** 2)) ** 2 * W**2 * np.sin(T) ** 2
    gen = contourpy.contour_generator(W, T, np.ma.masked_invalid(scaled))
    lines = gen.lines(0.0)
    return sf, (np.concatenate(lines) if lines else np.zeros((0, 2)))


def main():
    rows = []
    for model in tb.MODEL_NAMES:
        for lam in (0.6, 0.9, 1.1, 1.5):
            sf = slow_functions(model, lam=lam, alpha=ALPHA, mu=MU, rho=RHO)
            t0 = time.perf_counter()
            branches = tb.nutation_boundaries(model, lam=lam)
            t_cont = time.perf_counter() - t0
            pts = np.concatenate([np.column_stack([b.W, b.theta]) for b in branches])
            sample = pts[:: max(1, len(pts) // 200)]
            e_cont = projection_error(sf, sample)
            grid_res = {}
            for n in (200, 800):
                t0 = time.perf_counter()
                _, cpts = contour_points(model, lam, n)
                grid_res[n] = (time.perf_counter() - t0, projection_error(sf, cpts[:: max(1, len(cpts) // 200)]))
            (t200, e200), (t800, e800) = grid_res[200], grid_res[800]
            order = np.log(e200 / e800) / np.log(4) if e800 > 0 and e200 > 0 else 2.0
            n_match = 800 * (e800 / max(e_cont, 1e-16)) ** (1 / max(order, 0.5))
            t_match = t800 * (n_match / 800) ** 2
            rows.append((model, lam, t_cont, e_cont, t200, e200, t800, e800, n_match, t_match))
            print(
                f"{model:9s} lam={lam:3.1f} | continuation {t_cont:5.2f} s, error {e_cont:8.1e} | "
                f"grid 200^2 {t200:5.2f} s, error {e200:8.1e} | grid 800^2 {t800:5.2f} s, error {e800:8.1e} | "
                f"grid for matched accuracy: N ~ {n_match:9.3g}, ~{t_match:9.3g} s, "
                f"ratio grid/continuation ~ {t_match / t_cont:8.3g}x"
            )
    t_cont = sum(r[2] for r in rows)
    t800 = sum(r[6] for r in rows)
    print(
        f"total: continuation {t_cont:.1f} s (error <= {max(r[3] for r in rows):.1e}); "
        f"grid 800^2 {t800:.1f} s (error <= {max(r[7] for r in rows):.1e}); "
        f"time ratio grid 800^2 / continuation = {t800 / t_cont:.2f}"
    )


if __name__ == "__main__":
    main()
