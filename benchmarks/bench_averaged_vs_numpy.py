"""Benchmark: the averaged field on 10^6 points, tippe_bif's `averaged_rates` against the numpy closed form.

Baseline: the seed's closed forms (5.1) viscous and (6.1) dry, with the corrections of docs/seed-errata.md,
written here in numpy from scratch, with the precession's quantities in closed form (docs/theory.md):

    u = W c - 1/W,  ups = W - c/W,  L = ups - alpha u,  U = s (u/lam - (c - alpha) W)      (c, s = cos, sin Theta)
    L_W = 1 + c/W^2 - alpha (c + 1/W^2),  L_Theta = s/W + alpha W s
    V'' = W^2 + 2c + 1/W^2 (the effective potential's curvature at the precession), m = 1 + mu alpha^2 s^2,
    omega0^2 = V''/m,  D = d(u, ups)/d(W, Theta) = s V''/W.

Both compute dW/dtau, dTheta/dtau and the growth rate of the nutation amplitude (all / eps) on a 1000 x 1000
(W, Theta) grid; tippe_bif also returns U, L, L_rate, omega0 and marks undefined points with NaN.  The script
prints the largest relative difference (the two must agree) and the wall times, best of interleaved runs,
after one warm-up call (which builds, or loads from the disk cache, the compiled field).
"""

from __future__ import annotations

import time

import numpy as np

import tippe_bif as tb
from timing import best_times

ALPHA, MU, RHO, LAM = 0.2, 2.25, 0.07, 0.9


def numpy_closed_form(model, W, T, lam=LAM, a=ALPHA, mu=MU):
    c, s = np.cos(T), np.sin(T)
    u = W * c - 1 / W
    L = (W - c / W) - a * u
    U = s * (u / lam - (c - a) * W)
    L_W = 1 + c / W**2 - a * (c + 1 / W**2)
    L_T = s / W + a * W * s
    V2 = W**2 + 2 * c + 1 / W**2
    m = 1 + mu * a**2 * s**2
    w2 = V2 / m
    D = s * V2 / W
    w2_W = (2 * W - 2 / W**3) / m
    w2_T = -2 * s / m - V2 * (2 * mu * a**2 * s * c) / m**2
    jac = w2_W * L_T - w2_T * L_W
    xi1 = -((1 - a * c) ** 2) / (2 * a * m)
    if model == "viscous":
        factor = U
        xi2 = s / a * (L / 2 - (1 - a * c) * W) * L_W
        xi3 = s / (4 * a * w2) * jac - (c - mu * a**2 / 2 * w2 * s**2) / a * L_W
        rate = xi1 + (xi2 + U * xi3) / D
    else:
        factor = np.sign(U)
        xi3 = s / (4 * a * w2) * jac - (c - mu * a**2 * w2 * s**2) / (2 * a) * L_W
        rate = (xi1 + U * xi3 / D) / np.abs(U)
    return {"W": -s * factor * L_T / (a * D), "theta": s * factor * L_W / (a * D), "c": rate}


def main(n=1000):
    W, T = np.meshgrid(np.linspace(-3, 3, n), np.linspace(0.05, np.pi - 0.05, n))
    for model in ("viscous", "dry"):
        t0 = time.perf_counter()
        ours = tb.averaged_rates(model, W, T, lam=LAM, alpha=ALPHA, mu=MU, rho=RHO)
        t_first = time.perf_counter() - t0
        with np.errstate(all="ignore"):
            ref = numpy_closed_form(model, W, T)
            worst = 0.0
            for key in ("W", "theta", "c"):
                both = np.isfinite(ours[key]) & np.isfinite(ref[key])
                rel = np.abs(ours[key] - ref[key])[both] / (1 + np.abs(ref[key][both]))
                worst = max(worst, float(np.max(rel)))

            def ours_fn(model=model):
                return tb.averaged_rates(model, W, T, lam=LAM, alpha=ALPHA, mu=MU, rho=RHO)

            def numpy_fn(model=model):
                return numpy_closed_form(model, W, T)

            t_ours, t_np = best_times([ours_fn, numpy_fn])
        print(
            f"{model:8s} {n}x{n} points: tippe_bif {t_ours:.3f} s (first call {t_first:.2f} s), "
            f"numpy closed form {t_np:.3f} s, ratio tippe_bif / numpy = {t_ours / t_np:.2f}; "
            f"largest relative difference {worst:.1e}"
        )


if __name__ == "__main__":
    main()
