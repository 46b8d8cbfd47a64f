"""Benchmark: one outcome-atlas cell (`outcome`) against scipy's LSODA on a plain-Python right-hand side.

The cell of issue 20: viscous friction, lam = 0.9, spin 8, tilt 0.05, eps = 0.2, t_max = 600 (it inverts and has
not settled by t_max, so both runs cover [0, 600]).  Baseline: `solve_ivp(method="LSODA")` of the same Newton-Euler
equations written with Python floats (the fastest plain-Python form; checked against the CasADi field at random
states first), at the cell's rtol/atol, with output at the cell's samples (800 per settling window).  The cell's
time includes everything `outcome` does (settling test, diagnostics); its integrator is built (and compiled) once
before the timing, as an atlas run does once per worker process.  Also shown: the previous cell, which integrated
the windows with `simulate_newton_euler` (a CasADi integrator built for every chunk of 50 outputs).
Best of interleaved repeats (benchmarks/timing.py).  Run: python benchmarks/bench_outcome_cell.py
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from timing import best_times
from tippe_bif.analysis.inversion import contact_slip, initial_state
from tippe_bif.analysis.outcome import SAMPLES_PER_WINDOW, classify, outcome, settle_window
from tippe_bif.analysis.simulation import simulate_newton_euler
from tippe_bif.model.newton_euler import newton_euler_model
from tippe_bif.model.parameters import TopParameters

LAM, ALPHA, MU, RHO, EPS = 0.9, 0.2, 2.25, 0.07, 0.2
SPIN, TILT, T_MAX = 8.0, 0.05, 600.0
RTOL, ATOL = 1e-9, 1e-10  # outcome's defaults


def python_rhs(t, x, lam, alpha, mu, eps):
    """Newton-Euler field with viscous friction f = -v_P, in Python floats (docstring of model/newton_euler)."""
    _, _, vx, vy, w, qx, qy, qz, ox, oy, oz = x
    n2 = w * w + qx * qx + qy * qy + qz * qz
    ex, ey, ez = 2 * (qx * qz + w * qy) / n2, 2 * (qy * qz - w * qx) / n2, (w * w - qx * qx - qy * qy + qz * qz) / n2
    rx, ry, rz = alpha * ex, alpha * ey, alpha * ez - 1.0  # r_GP = alpha e_zeta - e_Z
    fx, fy = -(vx + oy * rz - oz * ry), -(vy + oz * rx - ox * rz)  # f = -v_P
    gx, gy = eps * fx, eps * fy  # e_Z + eps f
    m1x, m1y, m1z = (ry - rz * gy) / alpha, (rz * gx - rx) / alpha, (rx * gy - ry * gx) / alpha
    k_inv = 1 / lam - 1
    d = ex * m1x + ey * m1y + ez * m1z
    bx, by = m1x + k_inv * d * ex, m1y + k_inv * d * ey
    bz = m1z + k_inv * d * ez
    a = (lam - 1) * (ox * ex + oy * ey + oz * ez)
    iox, ioy, ioz = ox + a * ex, oy + a * ey, oz + a * ez  # I omega
    hx, hy, hz = oy * ioz - oz * ioy, oz * iox - ox * ioz, ox * ioy - oy * iox
    d = ex * hx + ey * hy + ez * hz
    cx, cy, cz = -(hx + k_inv * d * ex), -(hy + k_inv * d * ey), -(hz + k_inv * d * ez)
    wx, wy = oy * ez - oz * ey, oz * ex - ox * ez  # omega x e_zeta
    ma2 = mu * alpha * alpha
    normal = (1 - ma2 * (cx * ey - cy * ex + ox * wy - oy * wx)) / (1 + ma2 * (bx * ey - by * ex))
    k, s = eps * normal / (mu * alpha), 1 - n2
    return [
        vx,
        vy,
        k * fx,
        k * fy,
        -0.5 * (ox * qx + oy * qy + oz * qz) + s * w,
        0.5 * (w * ox + oy * qz - oz * qy) + s * qx,
        0.5 * (w * oy + oz * qx - ox * qz) + s * qy,
        0.5 * (w * oz + ox * qy - oy * qx) + s * qz,
        normal * bx + cx,
        normal * by + cy,
        normal * bz + cz,
    ]


def theta_of(x: np.ndarray) -> np.ndarray:
    """Nutation angle of states x (11, n)."""
    w, qx, qy, qz = x[4:8]
    ez = (w * w - qx * qx - qy * qy + qz * qz) / (w * w + qx * qx + qy * qy + qz * qz)
    return np.arccos(np.clip(ez, -1.0, 1.0))


def main() -> None:
    params = TopParameters(lam=LAM, alpha=ALPHA, mu=MU, rho=RHO, eps=EPS)
    nem = newton_euler_model("viscous")
    rng = np.random.default_rng(0)
    err = max(
        float(
            np.abs(
                np.array(python_rhs(0, x, LAM, ALPHA, MU, EPS)) - np.array(nem.rhs(x, params.vector(), 1e-6)).ravel()
            ).max()
        )
        for x in rng.normal(size=(20, 11))
    )
    print(f"Python vs CasADi right-hand side, max |diff| over 20 random states: {err:.1e}")
    assert err < 1e-12, "the baseline does not integrate the same equations"

    kwargs = {"lam": LAM, "spin": SPIN, "tilt": TILT, "eps": EPS, "alpha": ALPHA, "mu": MU, "rho": RHO, "t_max": T_MAX}
    cell = outcome("viscous", **kwargs)  # builds the compiled integrator (once per process), outside the timing
    window = settle_window(lam=LAM, spin=SPIN, eps=EPS)
    n_windows = math.ceil(cell.t_end / window - 1e-9)
    t_eval = np.unique(
        np.concatenate(
            [
                np.linspace(k * window, min((k + 1) * window, cell.t_end), SAMPLES_PER_WINDOW + 1)
                for k in range(n_windows)
            ]
        )
    )
    x0 = initial_state(SPIN, TILT)
    scipy_run: dict = {}
    old_run: dict = {}

    def run_cell():
        return outcome("viscous", **kwargs)

    def run_scipy():
        scipy_run["sol"] = solve_ivp(
            python_rhs,
            (0.0, cell.t_end),
            x0,
            method="LSODA",
            t_eval=t_eval,
            rtol=RTOL,
            atol=ATOL,
            args=(LAM, ALPHA, MU, EPS),
        )

    def run_previous():  # the previous cell: the same windows through simulate_newton_euler
        x = x0
        for k in range(n_windows):
            grid = np.linspace(k * window, min((k + 1) * window, cell.t_end), SAMPLES_PER_WINDOW + 1)
            seg = simulate_newton_euler("viscous", x, params, grid, rtol=RTOL, atol=ATOL)
            contact_slip(seg, ALPHA)
            x = seg.x[-1]
        old_run["x"] = x

    t_cell, t_scipy = best_times([run_cell, run_scipy], repeats=5)
    (t_previous,) = best_times([run_previous], repeats=1)
    sol = scipy_run["sol"]
    last = t_eval >= t_eval[-1] - window
    theta_scipy = float(theta_of(sol.y[:, last]).mean())
    print(
        f"cell: viscous, lam = {LAM}, spin = {SPIN}, tilt = {TILT}, eps = {EPS}, t_max = {T_MAX:g}: {cell.final}, "
        f"theta_final = {cell.theta_final:.6f}, t_end = {cell.t_end:g}, {cell.stop_reason}"
    )
    print(
        f"scipy LSODA over the same span: theta_final = {theta_scipy:.6f} ({classify(theta_scipy)}), "
        f"{sol.nfev} right-hand-side calls"
    )
    print(f"  outcome (compiled window integrator)   {t_cell:8.3f} s")
    print(f"  scipy solve_ivp LSODA, Python rhs      {t_scipy:8.3f} s")
    print(f"  previous cell (simulate_newton_euler)  {t_previous:8.3f} s  (one run)")
    print(
        f"speed-up of the cell over scipy LSODA: {t_scipy / t_cell:.1f}x;  over the previous cell: {t_previous / t_cell:.1f}x"
    )


if __name__ == "__main__":
    main()
