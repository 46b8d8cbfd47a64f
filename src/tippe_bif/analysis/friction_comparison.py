"""What the Pade approximation of the Contensou law changes: the exact and the Pade law side by side.

Numbers only (numpy in, numpy out, no I/O): the data products of the friction-models study.

* `law_comparison(s)`: f, m of the Hertz disc (exact) and of the Pade forms against s = |v|/(sigma |omega|), with
  their relative errors (Pade - exact) / exact.
* `drift_comparison(...)`: on a (W, Theta) grid the averaged drift of both laws, the ratio |Pade| / |exact| of the
  drift speeds and the angle from the exact to the Pade drift, the two nutation growth rates and the slip ratio.
* `boundary_shift(...)`: the nutation boundaries of both laws and how far they are apart (distance from each point
  of one to the nearest point of the other, both ways).
* `spin_decay_on_no_slip_curve(...)`: the rate of Jellett's L along the no-slip curve U = 0, at zero amplitude
  (the averaged rate) and averaged over a frictionless nutation of finite amplitude c (integrated, one period).
* `inversion_comparison(...)`: does a fast top started near upright invert, and when, under each law.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.model.averaged import evaluate_field
from tippe_bif.model.contact_disc import disc_resultants
from tippe_bif.model.equations import invariant_expressions, regular_precession_state, rhs_expressions
from tippe_bif.model.friction import (
    CONTENSOU_FORCE_SPIN_WEIGHT,
    CONTENSOU_TORQUE_SLIP_WEIGHT,
    CONTENSOU_TORQUE_SPIN_WEIGHT,
)
from tippe_bif.model.parameters import TOP_DEFAULTS, TopParameters, takes_top

PADE, EXACT = "contensou", "contensou_exact"


def law_comparison(s) -> dict[str, np.ndarray]:
    """f, m of the exact disc law and of the Pade forms at slip ratios s > 0, and the relative errors of the latter."""
    s = np.asarray(s, dtype=float)
    f_exact, m_exact = disc_resultants(s)
    f_pade = s / (s + CONTENSOU_FORCE_SPIN_WEIGHT)
    m_pade = 1.0 / (CONTENSOU_TORQUE_SLIP_WEIGHT * s + CONTENSOU_TORQUE_SPIN_WEIGHT)
    return {
        "s": s,
        "f_exact": f_exact,
        "m_exact": m_exact,
        "f_pade": f_pade,
        "m_pade": m_pade,
        "f_rel_error": (f_pade - f_exact) / f_exact,
        "m_rel_error": (m_pade - m_exact) / m_exact,
    }


@takes_top
def drift_comparison(W, theta, *, lam, alpha, mu, rho, amplitude="paper") -> dict[str, np.ndarray]:
    """Averaged drift and nutation growth of both laws on broadcast (W, Theta), and how they differ.

    ratio = |(dW, dTheta)_pade| / |(dW, dTheta)_exact| (the plane's own metric); angle = the signed angle in degrees
    from the exact to the Pade drift, in (-180, 180]; slip_ratio = |U| / (rho |Omega0r|), the exact law's s.
    """
    p = [lam, alpha, mu, rho]
    ex, pa = evaluate_field(EXACT, W, theta, p), evaluate_field(PADE, W, theta, p)
    ew, et, pw, pt = ex["W"], ex["theta"], pa["W"], pa["theta"]
    with np.errstate(all="ignore"):
        ratio = np.hypot(pw, pt) / np.hypot(ew, et)
        angle = np.degrees(np.arctan2(ew * pt - et * pw, ew * pw + et * pt))
        slip_ratio = np.abs(ex["U"]) / (rho * np.abs(ex["spin_r"]))
    return {
        "W": np.broadcast_to(W, ratio.shape),
        "theta": np.broadcast_to(theta, ratio.shape),
        "W_rate_exact": ew,
        "theta_rate_exact": et,
        "W_rate_pade": pw,
        "theta_rate_pade": pt,
        "ratio": ratio,
        "angle_deg": angle,
        "growth_exact": ex[f"c_{amplitude}"],
        "growth_pade": pa[f"c_{amplitude}"],
        "L_rate_exact": ex["L_rate"],
        "L_rate_pade": pa["L_rate"],
        "slip_ratio": slip_ratio,
    }


def _points(branches) -> np.ndarray:
    pts = [np.column_stack([b.W, b.theta]) for b in branches if len(b.W)]
    return np.vstack(pts) if pts else np.empty((0, 2))


def _nearest_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each row of a, the distance to the nearest row of b (in the (W, Theta) plane)."""
    if len(a) == 0 or len(b) == 0:
        return np.full(len(a), np.nan)
    from scipy.spatial import cKDTree

    return cKDTree(b).query(a)[0]


@takes_top
def boundary_shift(*, lam, alpha, mu, rho, window=None, amplitude="paper") -> dict:
    """The nutation boundaries of both laws and their distances: {"exact": [...], "pade": [...], "exact_to_pade":
    distances from each exact-boundary point to the Pade boundary, "pade_to_exact": the converse}."""
    from tippe_bif.analysis.plane_curves import nutation_boundaries

    kw = dict(lam=lam, alpha=alpha, mu=mu, rho=rho, window=window, amplitude=amplitude)
    exact, pade = nutation_boundaries(EXACT, **kw), nutation_boundaries(PADE, **kw)
    pe, pp = _points(exact), _points(pade)
    return {
        "exact": exact,
        "pade": pade,
        "exact_to_pade": _nearest_distances(pe, pp),
        "pade_to_exact": _nearest_distances(pp, pe),
    }


_JELLETT_RATE: dict[str, ca.Function] = {}


def jellett_rate_function(model: str) -> ca.Function:
    """(x, p4) -> dL/dt / eps at eps -> 0 on the full state x: the pivot-torque balance of Jellett's L."""
    if model not in _JELLETT_RATE:
        from tippe_bif.model.friction import get_friction_law

        x, p4, eps = ca.SX.sym("x", 8), ca.SX.sym("p", 4), ca.SX.sym("eps")
        p5 = ca.vertcat(p4, eps)
        xdot, _n, _pw = rhs_expressions(get_friction_law(model), x, p5, 0.0)
        _E, u, ups, _ = invariant_expressions(x, p5)
        jellett = ups - p4[1] * u
        rate = ca.substitute(ca.dot(ca.gradient(jellett, x), ca.jacobian(xdot, eps)), eps, 0)
        _JELLETT_RATE[model] = ca.Function(f"jellett_rate_{model}", [x, p4], [rate])
    return _JELLETT_RATE[model]


@takes_top
def frictionless_orbit(W, theta, c, *, lam, alpha, mu, rho, n_samples=256) -> tuple[np.ndarray, float]:
    """One period of the frictionless nutation about (W, Theta) started at theta = Theta with Omega_x = c omega0.

    Returns (states on n_samples equally spaced times over [0, T), T).  c is the theta amplitude to first order.
    """
    from tippe_bif.analysis.simulation import simulate

    omega0 = float(evaluate_field("viscous", W, theta, [lam, alpha, mu, rho])["omega0"])
    x0 = regular_precession_state(W, theta, lam, omega_x=c * omega0)
    params = TopParameters(lam, alpha, mu, rho, eps=0.0)
    guess = 2 * np.pi / omega0
    t = np.linspace(0.0, 1.4 * guess, 1401)
    th = simulate("viscous", x0, params, t, rtol=1e-12, atol=1e-13).column("theta") - theta
    # theta returns to Theta going up after one period (it started there going up)
    k = np.nonzero((th[:-1] < 0) & (th[1:] >= 0) & (t[1:] > 0.5 * guess))[0]
    if len(k) == 0:
        raise AnalysisError(f"no nutation period found at W = {W}, Theta = {theta}, c = {c}")
    i = int(k[0])
    period = t[i] - th[i] * (t[i + 1] - t[i]) / (th[i + 1] - th[i])
    for _ in range(2):  # secant refinement on the exact flow
        tt = np.array([0.0, period])
        r = simulate("viscous", x0, params, tt, rtol=1e-12, atol=1e-13)
        dth = r.column("theta")[-1] - theta
        vel = float(r.column("Omega_x")[-1])  # d theta / dt = Omega_x
        period -= dth / vel
    samples = np.linspace(0.0, period, n_samples + 1)
    traj = simulate("viscous", x0, params, samples, rtol=1e-12, atol=1e-13)
    return np.asarray(traj.x)[:-1], float(period)


@takes_top
def orbit_mean_jellett_rate(model, states, *, lam, alpha, mu, rho) -> float:
    """Time average of dL/dt / eps over equally spaced samples of one period (trapezoid rule, periodic)."""
    fn = jellett_rate_function(model).map(len(states))
    return float(np.mean(np.array(fn(states.T, [lam, alpha, mu, rho]))))


# lam is positional in the three functions below (the study's friction_models product calls them so): the top's
# other parameters default to TOP_DEFAULTS, the one set of defaults, without `takes_top`'s keyword-only lam
def no_slip_curve(lam, *, alpha=TOP_DEFAULTS["alpha"], theta=None) -> tuple[np.ndarray, np.ndarray]:
    """Points (W, Theta) of U = 0: W^2 ((1 - lam) cos Theta + lam alpha) = 1, W > 0 (W < 0 is its mirror)."""
    theta = np.linspace(0.1, np.pi - 0.1, 40) if theta is None else np.asarray(theta, dtype=float)
    d = (1 - lam) * np.cos(theta) + lam * alpha
    ok = d > 0
    return 1 / np.sqrt(d[ok]), theta[ok]


def spin_decay_on_no_slip_curve(
    lam,
    amplitudes=(0.0, 0.05, 0.1),
    *,
    alpha=TOP_DEFAULTS["alpha"],
    mu=TOP_DEFAULTS["mu"],
    rho=TOP_DEFAULTS["rho"],
    theta=None,
    W_max=5.0,
) -> dict[str, np.ndarray]:
    """dL/dtau / eps along the no-slip curve (W > 0, W <= W_max) for both laws, per amplitude c.

    c = 0 is the averaged rate (`evaluate_field`'s L_rate); c > 0 the average over the frictionless nutation of
    amplitude c (`frictionless_orbit`), to first order in eps.
    """
    W, th = no_slip_curve(lam, alpha=alpha, theta=theta)
    keep = W <= W_max
    W, th = W[keep], th[keep]
    rows: dict[str, list] = {k: [] for k in ("W", "theta", "c", "L_rate_exact", "L_rate_pade")}
    p = [lam, alpha, mu, rho]
    for c in amplitudes:
        if c == 0:
            ex, pa = evaluate_field(EXACT, W, th, p)["L_rate"], evaluate_field(PADE, W, th, p)["L_rate"]
        else:
            ex, pa = np.empty(len(W)), np.empty(len(W))
            for i, (w, t) in enumerate(zip(W, th)):
                states, _T = frictionless_orbit(w, t, c, lam=lam, alpha=alpha, mu=mu, rho=rho)
                ex[i] = orbit_mean_jellett_rate(EXACT, states, lam=lam, alpha=alpha, mu=mu, rho=rho)
                pa[i] = orbit_mean_jellett_rate(PADE, states, lam=lam, alpha=alpha, mu=mu, rho=rho)
        for key, val in (("W", W), ("theta", th), ("c", np.full(len(W), c)), ("L_rate_exact", ex), ("L_rate_pade", pa)):
            rows[key].append(np.asarray(val, dtype=float))
    return {k: np.concatenate(v) for k, v in rows.items()}


def inversion_comparison(
    lam, *, alpha=TOP_DEFAULTS["alpha"], mu=TOP_DEFAULTS["mu"], rho=TOP_DEFAULTS["rho"], eps=TOP_DEFAULTS["eps"]
) -> list[dict]:
    """Whether and when a fast top started near upright inverts, under each law (same spin: the Pade default)."""
    from tippe_bif.analysis.inversion import default_spin, invert

    spin = default_spin(PADE, lam=lam, alpha=alpha, mu=mu, rho=rho, eps=eps)
    out = []
    for model in (PADE, EXACT):
        r = invert(model, lam=lam, spin=spin, alpha=alpha, mu=mu, rho=rho, eps=eps)
        out.append(
            {
                "model": model,
                "lam": lam,
                "spin": spin,
                "inverted": bool(r.inverted),
                "time_to_invert": r.time_to_invert,
                "max_theta": r.max_theta,
                "stop_reason": r.stop_reason,
            }
        )
    return out


__all__ = [
    "law_comparison",
    "drift_comparison",
    "boundary_shift",
    "jellett_rate_function",
    "frictionless_orbit",
    "orbit_mean_jellett_rate",
    "no_slip_curve",
    "spin_decay_on_no_slip_curve",
    "inversion_comparison",
]
