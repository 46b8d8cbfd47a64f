"""Benchmark: our CasADi/CVODES Newton-Euler simulator vs scipy solve_ivp on a hand-written numpy right-hand side.

The run is the inversion of a fast viscous top (lam = 0.9, eps = 0.05, from tilt 0.05 to t = 240, which is
where `invert` stops it), at the same rtol/atol for every integrator.  The numpy field below is an
independent transcription of the equations in the docstring of `tippe_bif.model.newton_euler` (it is first
checked against the CasADi field at random states).  scipy is run with DOP853 (explicit: the viscous problem
at eps = 0.05 is not stiff, so this is scipy's fastest fair choice at tight tolerance) and LSODA (switches to
BDF if it detects stiffness, the closest analogue of CVODES-BDF).  Run: python benchmarks/bench_simulator.py
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from tippe_bif.analysis.inversion import initial_state
from tippe_bif.analysis.simulation import simulate_newton_euler
from tippe_bif.model.newton_euler import newton_euler_model
from tippe_bif.model.parameters import TopParameters

LAM, ALPHA, MU, RHO, EPS = 0.9, 0.2, 2.25, 0.07, 0.05
SPIN, TILT, T_END = 9.55, 0.05, 240.0
RTOL, ATOL = 1e-9, 1e-10
E_Z = np.array([0.0, 0.0, 1.0])


def numpy_rhs(t, x, lam=LAM, alpha=ALPHA, mu=MU, eps=EPS):
    """Newton-Euler field with viscous friction f = -v_P (no pivot torque), plain numpy."""
    q = x[4:8]
    w, qx, qy, qz = q
    n2 = q @ q
    e_zeta = np.array([2 * (qx * qz + w * qy), 2 * (qy * qz - w * qx), w * w - qx * qx - qy * qy + qz * qz]) / n2
    omega = x[8:11]
    v_g = np.array([x[2], x[3], -alpha * np.cross(omega, e_zeta)[2]])
    r_gp = alpha * e_zeta - E_Z
    slip = v_g + np.cross(omega, r_gp)
    f = np.array([-slip[0], -slip[1], 0.0])
    ezez = np.outer(e_zeta, e_zeta)
    inertia = np.eye(3) + (lam - 1) * ezez
    inv_inertia = np.eye(3) + (1 / lam - 1) * ezez
    m1 = np.cross(r_gp, E_Z + eps * f) / alpha
    b = inv_inertia @ m1
    c = -inv_inertia @ np.cross(omega, inertia @ omega)
    centripetal = np.cross(omega, np.cross(omega, e_zeta))
    normal = (1 - mu * alpha**2 * (np.cross(c, e_zeta)[2] + centripetal[2])) / (
        1 + mu * alpha**2 * np.cross(b, e_zeta)[2]
    )
    d_omega = normal * b + c
    d_v = eps * normal * f / (mu * alpha)
    dq = 0.5 * np.concatenate([[-omega @ q[1:]], w * omega + np.cross(omega, q[1:])]) + (1 - n2) * q
    return np.concatenate([x[2:4], d_v[:2], dq, d_omega])


def theta_of(x):
    q = x[4:8]
    w, qx, qy, qz = q
    return float(np.arccos(np.clip((w * w - qx * qx - qy * qy + qz * qz) / (q @ q), -1, 1)))


def main():
    params = TopParameters(lam=LAM, alpha=ALPHA, mu=MU, rho=RHO, eps=EPS)
    nem = newton_euler_model("viscous")
    rng = np.random.default_rng(0)
    err = 0.0
    for _ in range(20):
        x = rng.normal(size=11)
        err = max(err, np.abs(numpy_rhs(0, x) - np.array(nem.rhs(x, params.vector(), 1e-6)).ravel()).max())
    print(f"numpy vs CasADi right-hand side, max |diff| over 20 random states: {err:.2e}")

    x0 = initial_state(SPIN, TILT)
    t_out = np.linspace(0.0, T_END, 481)
    nem.rhs(x0, params.vector(), 1e-6)  # build/warm the CasADi Function outside the timing
    t0 = time.perf_counter()
    traj = simulate_newton_euler("viscous", x0, params, t_out, rtol=RTOL, atol=ATOL)
    t_casadi = time.perf_counter() - t0
    x_casadi = traj.x[-1]
    inv = nem.invariants
    results = {"CasADi/CVODES (simulate_newton_euler)": (t_casadi, x_casadi)}
    for method in ("DOP853", "LSODA"):
        t0 = time.perf_counter()
        sol = solve_ivp(numpy_rhs, (0.0, T_END), x0, method=method, rtol=RTOL, atol=ATOL, t_eval=t_out)
        dt = time.perf_counter() - t0
        results[f"scipy {method} + numpy rhs ({sol.nfev} rhs calls)"] = (dt, sol.y[:, -1])

    print(f"\nviscous, lam={LAM}, spin={SPIN}, tilt={TILT}, t_end={T_END}, rtol={RTOL:g}, atol={ATOL:g}")
    print(f"{'integrator':52s} {'wall [s]':>9s} {'ratio':>7s} {'theta_end':>10s} {'E_end':>12s} {'L_end':>12s}")
    for name, (dt, xf) in results.items():
        e, _u, _ups, l_j = (float(v) for v in inv(xf, params.vector()))
        print(f"{name:52s} {dt:9.3f} {dt / t_casadi:7.1f} {theta_of(xf):10.6f} {e:12.8f} {l_j:12.8f}")
    print("\nfinal-state agreement with CVODES (q normalised):")
    ref = x_casadi.copy()
    ref[4:8] /= np.linalg.norm(ref[4:8])
    for name, (_dt, xf) in list(results.items())[1:]:
        xf = xf.copy()
        xf[4:8] /= np.linalg.norm(xf[4:8])
        print(
            f"  {name:52s} max|dx| = {np.abs(xf - ref).max():.2e}, |d theta| = {abs(theta_of(xf) - theta_of(ref)):.2e}"
        )


if __name__ == "__main__":
    main()
