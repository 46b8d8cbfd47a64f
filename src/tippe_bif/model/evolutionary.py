"""The special evolutionary variables: regular precessions (W, Theta), their integrals, and the nutation.

Everything is a CasADi expression of (W, Theta) with the top's parameters as symbols, so the continuation
can differentiate through it.  Conventions (seed section 3, corrected):

  u   = lam Omega_z            = W cos Theta - 1/W          (axial angular momentum)
  ups = Omega_y sin + lam Omega_z cos = W - cos Theta / W   (vertical angular momentum; the seed drops the lam)
  L   = ups - alpha u                                        (Jellett's integral)
  U   = sin Theta (Omega_z0 - (cos Theta - alpha) W)         (slip of P along the line of nodes)
  Omega0r = W sin^2 Theta + Omega_z0 cos Theta                (vertical spin at the precession)

The reduced (Routh) dynamics of theta at fixed (u, ups) is that of the Lagrangian
  (1/2) m(theta) theta'^2 - V(theta; u, ups),  m = 1 + mu alpha^2 sin^2 theta,
  V = (ups - u cos theta)^2 / (2 sin^2 theta) + u^2/(2 lam) - cos theta,
whose critical points are the regular precessions; omega0^2 = V''(Theta)/m(Theta).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

TOP_PARAM_NAMES = ("lam", "alpha", "mu", "rho")


def top_symbols():
    W = ca.SX.sym("W")
    theta = ca.SX.sym("Theta")
    p = ca.SX.sym("p", len(TOP_PARAM_NAMES))
    return W, theta, p


def momenta(W, theta):
    """(u, upsilon) of the regular precession (W, Theta), the seed's (3.6)."""
    return momenta_from_cos(W, ca.cos(theta))


def momenta_from_cos(W, cos_theta):
    """(u, upsilon) as functions of (W, cos Theta): smooth through the vertical states cos Theta = +-1."""
    return W * cos_theta - 1 / W, W - cos_theta / W


def rolling_residual_from_cos(W, cos_theta, lam, alpha):
    """U / sin Theta = Omega_z0 - (cos Theta - alpha) W: zero on the rolling precessions."""
    u, _ = momenta_from_cos(W, cos_theta)
    return u / lam - (cos_theta - alpha) * W


def jellett_from_cos(W, cos_theta, alpha):
    u, ups = momenta_from_cos(W, cos_theta)
    return ups - alpha * u


def effective_potential(angle, u, ups, lam):
    return (ups - u * ca.cos(angle)) ** 2 / (2 * ca.sin(angle) ** 2) + u**2 / (2 * lam) - ca.cos(angle)


def nutation_mass(angle, alpha, mu):
    return 1 + mu * alpha**2 * ca.sin(angle) ** 2


@dataclass(frozen=True)
class PrecessionQuantities:
    """SX expressions of one regular precession, all functions of (W, Theta, p)."""

    u: ca.SX
    ups: ca.SX
    jellett: ca.SX
    omega_y0: ca.SX
    omega_z0: ca.SX
    slip_U: ca.SX
    rolling_residual: ca.SX  # U / sin(Theta), smooth through Theta = 0 and pi: zero on the rolling precessions
    spin_r: ca.SX
    omega0_sq: ca.SX
    mass: ca.SX
    V2: ca.SX  # V''(Theta) at fixed (u, ups)
    V3: ca.SX  # V'''(Theta)
    mass_slope: ca.SX  # m'(Theta)
    D: ca.SX  # d(u, ups)/d(W, Theta)
    dE0_du: ca.SX  # dE0/du at fixed ups, E0(u, ups) = V(Theta(u, ups); u, ups)
    dE0_dups: ca.SX


def precession_quantities(W, theta, p) -> PrecessionQuantities:
    lam, alpha, mu, _rho = ca.vertsplit(p)
    u, ups = momenta(W, theta)
    omega_z0 = u / lam
    omega_y0 = W * ca.sin(theta)
    rolling_residual = rolling_residual_from_cos(W, ca.cos(theta), lam, alpha)
    slip_U = ca.sin(theta) * rolling_residual
    spin_r = W * ca.sin(theta) ** 2 + omega_z0 * ca.cos(theta)
    # V and m are differentiated in the angle at frozen momenta: a fresh symbol, then substitute Theta.
    ang, us, vs = ca.SX.sym("ang"), ca.SX.sym("us"), ca.SX.sym("vs")
    V = effective_potential(ang, us, vs, lam)
    m = nutation_mass(ang, alpha, mu)
    V1 = ca.gradient(V, ang)
    V2 = ca.gradient(V1, ang)
    V3 = ca.gradient(V2, ang)
    sub = lambda e: ca.substitute(ca.substitute(ca.substitute(e, ang, theta), us, u), vs, ups)  # noqa: E731
    V2t, V3t = sub(V2), sub(V3)
    mt, m1t = sub(m), sub(ca.gradient(m, ang))
    D = ca.det(ca.jacobian(ca.vertcat(u, ups), ca.vertcat(W, theta)))
    return PrecessionQuantities(
        u=u,
        ups=ups,
        jellett=ups - alpha * u,
        omega_y0=omega_y0,
        omega_z0=omega_z0,
        slip_U=slip_U,
        rolling_residual=rolling_residual,
        spin_r=spin_r,
        omega0_sq=V2t / mt,
        mass=mt,
        V2=V2t,
        V3=V3t,
        mass_slope=m1t,
        D=D,
        dE0_du=sub(ca.gradient(V, us)),
        dE0_dups=sub(ca.gradient(V, vs)),
    )


def precession_from_momenta(u: float, ups: float, W_guess: float | None = None):
    """Invert (3.6): the regular precessions (W, Theta) with the given (u, upsilon).

    W solves W^4 - ups W^3 - u W - 1 = 0 and cos Theta = W^2 - ups W must lie in [-1, 1].  Returns the list of
    all admissible (W, Theta) or, with W_guess, the one nearest to it (the branch chosen by continuity).
    """
    roots = np.roots([1.0, -ups, 0.0, -u, -1.0])
    out = []
    for r in roots:
        if abs(r.imag) > 1e-9 * max(1.0, abs(r)):
            continue
        W = float(r.real)
        # one Newton polish on the real quartic
        for _ in range(2):
            f = W**4 - ups * W**3 - u * W - 1
            df = 4 * W**3 - 3 * ups * W**2 - u
            if df != 0:
                W -= f / df
        cth = W * W - ups * W
        if -1.0 <= cth <= 1.0:
            out.append((W, float(np.arccos(cth))))
    if W_guess is None:
        return out
    if not out:
        return None
    return min(out, key=lambda wt: abs(wt[0] - W_guess))
