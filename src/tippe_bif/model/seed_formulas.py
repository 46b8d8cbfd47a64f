"""The seed's closed forms of the averaged equations, (5.1) viscous and (6.1) dry, as an independent check.

These are transcribed from the paper with the corrections listed in docs/seed-errata.md (D with sin^2,
the lam in upsilon).  They are not used by the package's computations, only by the tests, which compare
them with the general averaging procedure of `averaged`.  The rate of c they give is the growth rate of the
'paper' amplitude c~ (nutation energy h = omega0^2 c~^2 / 2).
"""

from __future__ import annotations

import casadi as ca

from tippe_bif.model.evolutionary import precession_quantities


def seed_closed_forms(model: str, W, theta, p) -> dict[str, ca.SX]:
    """dW/dtau, dTheta/dtau, (1/c~) dc~/dtau, all divided by eps, for model 'viscous' or 'dry'."""
    lam, alpha, mu, _rho = ca.vertsplit(p)
    pq = precession_quantities(W, theta, p)
    s, co = ca.sin(theta), ca.cos(theta)
    L = pq.jellett
    L_W, L_T = ca.gradient(L, W), ca.gradient(L, theta)
    w2 = pq.omega0_sq
    jac_w2_L = ca.gradient(w2, W) * L_T - ca.gradient(w2, theta) * L_W  # d(omega0^2, L)/d(W, Theta)
    D, U = pq.D, pq.slip_U
    xi1 = -((1 - alpha * co) ** 2) / (2 * alpha * (1 + mu * alpha**2 * s**2))
    if model == "viscous":
        factor = U
        xi2 = s / alpha * (L / 2 - (1 - alpha * co) * W) * L_W
        xi3 = s / (4 * alpha * w2) * jac_w2_L - (co - mu * alpha**2 / 2 * w2 * s**2) / alpha * L_W
        c_rate = xi1 + (xi2 + U * xi3) / D
    elif model == "dry":
        factor = U / ca.fabs(U)
        xi3s = s / (4 * alpha * w2) * jac_w2_L - (co - mu * alpha**2 * w2 * s**2) / (2 * alpha) * L_W
        c_rate = (xi1 + U * xi3s / D) / ca.fabs(U)
    else:
        raise ValueError(f"the seed gives closed forms for 'viscous' and 'dry' only; got {model!r}")
    return {
        "W": -s * factor * L_T / (alpha * D),
        "theta": s * factor * L_W / (alpha * D),
        "c_paper": c_rate,
    }
