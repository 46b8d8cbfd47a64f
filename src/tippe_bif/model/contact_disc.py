"""The exact Coulomb-Contensou resultants of a Hertz contact disc, in closed form, for CasADi and numpy.

A disc of radius sigma carries the Hertz pressure p(r) = 3N/(2 pi sigma^2) sqrt(1 - r^2/sigma^2); Coulomb's law holds
at every point, the centre slips with v and the body spins with omega about the normal.  The friction force opposes
v and the pivot torque opposes omega; per unit (friction coefficient x N) their sizes are f(s) and sigma m(s), with
s = |v| / (sigma |omega|) the distance of the instantaneous centre of rotation from the disc's centre, in sigma.
The derivation is in docs/theory.md ("The exact Contensou law"); the result is

    f(s) = (3 pi/8)(s - s^3/4)            + [s > 1] (3 / (4 s)) G(q)
    m(s) = (3 pi/16)(1 - s^2 + 3 s^4/8)   + [s > 1] (3 / 4)     H(q),      q = sqrt(s^2 - 1),
    G(q) = (3/4) q + q^3/4 - (3/4 + q^2/2 - q^4/4) arctan q            = (4/15) q^5 + O(q^7)
    H(q) = (3/16) q (1 - q^2) - (3/16 - q^2/8 + 3 q^4/16) arctan q      = -(4/15) q^5 + O(q^7).

So the law is a polynomial while the instantaneous centre lies inside the disc and picks up a (s - 1)^(5/2) term
once it leaves it: f and m are C^2 at s = 1 but not C^3 (their third derivatives diverge like (s - 1)^(-1/2) from
above).  Everywhere else they are analytic, and in terms of the vectors the force is analytic at v = 0 (omega != 0)
and at omega = 0 (v != 0): f is even in t = 1/s and m odd, f = 1 - t^2/10 - ..., m = t/5 + t^3/70 + ...

Numerically: the arctan forms G, H cancel to O(q^5) near the rim and are replaced there by their Taylor series;
at large s the polynomial and arctan parts cancel to O(1), and the Taylor series of f and m/t in t^2 are used.
Each piece is evaluated in its own if_else branch, so CasADi's derivatives are those of the branch in use; the
series coefficients come from the binomial series of arcsin, arctan and the square roots (exact rationals).
"""

from __future__ import annotations

from fractions import Fraction
from math import comb, pi

import casadi as ca
import numpy as np

# Where each representation is used (in s^2 = x, and q^2 = x - 1): the rim series for q^2 <= RIM_SERIES_Q2, the
# large-s series in t^2 = 1/x for x >= FAR_SERIES_X.  Both bounds keep every piece within rounding (1e-15 relative)
# and CasADi's second derivatives within ~1e-13 relative (tests/test_contact_disc.py).
RIM_SERIES_Q2 = 0.09
FAR_SERIES_X = 4.0
N_RIM_TERMS = 18
N_FAR_TERMS = 28

# f'(0): the viscous coefficient of the disc at small slip, and the torque at zero slip (both shared with the Pade law)
SMALL_SLIP_FORCE_SLOPE = 3 * pi / 8
ZERO_SLIP_TORQUE = 3 * pi / 16


def _arcsin_coeff(n: int) -> Fraction:
    """Coefficient of t^(2n+1) in arcsin t."""
    if n < 0:
        return Fraction(0)
    return Fraction(comb(2 * n, n), 4**n * (2 * n + 1))


def _arctan_coeff(n: int) -> Fraction:
    """Coefficient of q^(2n+1) in arctan q."""
    return Fraction((-1) ** n, 2 * n + 1) if n >= 0 else Fraction(0)


def _binomial_coeff(power: Fraction, n: int) -> Fraction:
    """Coefficient of t^(2n) in (1 - t^2)^power."""
    if n < 0:
        return Fraction(0)
    c = Fraction(1)
    for k in range(n):
        c *= (power - k) / (k + 1)
    return c * (-1) ** n


def far_force_coefficients(n_terms: int = N_FAR_TERMS) -> list[Fraction]:
    """f = sum_k a_k t^(2k), from f = (3/4)[(1/t - 1/(4 t^3)) arcsin t + (3/4) sqrt(1-t^2) + (1-t^2)^(3/2)/(4 t^2)]."""
    half, three_halves = Fraction(1, 2), Fraction(3, 2)
    return [
        Fraction(3, 4)
        * (
            _arcsin_coeff(k)
            - _arcsin_coeff(k + 1) / 4
            + Fraction(3, 4) * _binomial_coeff(half, k)
            + _binomial_coeff(three_halves, k + 1) / 4
        )
        for k in range(n_terms)
    ]


def far_torque_coefficients(n_terms: int = N_FAR_TERMS) -> list[Fraction]:
    """m/t = sum_k b_k t^(2k), from m = (3/4)[(3/(16 t^4) - 1/(2 t^2) + 1/2) arcsin t + (3/16) sqrt(1-t^2)(2t^2-1)/t^3]."""
    half = Fraction(1, 2)
    return [
        Fraction(3, 4)
        * (
            Fraction(3, 16) * _arcsin_coeff(k + 2)
            - _arcsin_coeff(k + 1) / 2
            + _arcsin_coeff(k) / 2
            + Fraction(3, 16) * (2 * _binomial_coeff(half, k + 1) - _binomial_coeff(half, k + 2))
        )
        for k in range(n_terms)
    ]


def rim_coefficients(n_terms: int = N_RIM_TERMS) -> tuple[list[Fraction], list[Fraction]]:
    """G = q^5 sum_k g_k q^(2k), H = q^5 sum_k h_k q^(2k): the terms q, q^3 cancel exactly (checked here)."""
    a = _arctan_coeff
    g = [-Fraction(3, 4) * a(k) - a(k - 1) / 2 + a(k - 2) / 4 for k in range(n_terms + 2)]
    h = [-Fraction(3, 16) * a(k) + a(k - 1) / 8 - Fraction(3, 16) * a(k - 2) for k in range(n_terms + 2)]
    g[0] += Fraction(3, 4)
    g[1] += Fraction(1, 4)
    h[0] += Fraction(3, 16)
    h[1] -= Fraction(3, 16)
    assert g[0] == g[1] == h[0] == h[1] == 0
    return g[2:], h[2:]


_FAR_F = [float(c) for c in far_force_coefficients()]
_FAR_M = [float(c) for c in far_torque_coefficients()]
_RIM_G, _RIM_H = ([float(c) for c in cs] for cs in rim_coefficients())


def _horner(coefficients, z):
    acc = coefficients[-1]
    for c in reversed(coefficients[:-1]):
        acc = acc * z + c
    return acc


def _rim_corrections(x):
    """(3/(4x)) G(q) and (3/4) H(q), q^2 = x - 1 > 0, as (force/s, torque) corrections to the polynomials."""
    q2 = ca.if_else(x > 1, x - 1, 1.0)  # a harmless argument where the correction is not used (see below)
    q = ca.sqrt(q2)
    atan = ca.atan(q)
    g_closed = 0.75 * q + q * q2 / 4 - (0.75 + q2 / 2 - q2 * q2 / 4) * atan
    h_closed = 3.0 / 16 * q * (1 - q2) - (3.0 / 16 - q2 / 8 + 3.0 / 16 * q2 * q2) * atan
    q5 = q2 * q2 * q
    near_rim = q2 <= RIM_SERIES_Q2
    g = ca.if_else(near_rim, q5 * _horner(_RIM_G, q2), g_closed)
    h = ca.if_else(near_rim, q5 * _horner(_RIM_H, q2), h_closed)
    return 0.75 * g / x, 0.75 * h


def force_over_s_and_torque(x):
    """(f(s)/s, m(s)) as CasADi expressions of x = s^2 (valid for x < FAR_SERIES_X; exact at every such x)."""
    f_over_s = SMALL_SLIP_FORCE_SLOPE * (1 - x / 4)
    m = ZERO_SLIP_TORQUE * (1 - x + 0.375 * x * x)
    df, dm = _rim_corrections(x)
    outside = x > 1
    return f_over_s + ca.if_else(outside, df, 0), m + ca.if_else(outside, dm, 0)


def far_force_and_torque_over_t(t2):
    """(f, m/t) as CasADi expressions of t^2 = 1/s^2 (the large-s series, used for t^2 <= 1/FAR_SERIES_X)."""
    return _horner(_FAR_F, t2), _horner(_FAR_M, t2)


def disc_law_coefficients(slip_sq, spin_sq, radius):
    """(force per unit slip, torque per unit spin) of the disc: F = -a v, M = -b omega, per unit friction x N.

    slip_sq = |v|^2 and spin_sq = omega^2 (possibly regularised), radius = sigma.  a = f(s)/|v|, b = sigma m(s)/|omega|,
    written so that neither divides by a vanishing |v| (s < 1: the polynomial branch) or |omega| (the far series),
    which keeps the law analytic at v = 0 (omega != 0) and at omega = 0 (v != 0).  Undefined (NaN) only at
    v = omega = 0, like Coulomb's law at rest.
    """
    far = radius * radius * spin_sq * FAR_SERIES_X <= slip_sq
    # Each branch gets arguments at which it is finite even where it is not used: CasADi's second derivatives of
    # if_else multiply the unused branch's derivatives by zero, and 0 * inf would poison them with NaN.
    near_spin_sq, near_radius = ca.if_else(far, 1.0, spin_sq), ca.if_else(far, 1.0, radius)
    x = ca.if_else(far, 0.0, slip_sq / (near_radius * near_radius * near_spin_sq))
    f_over_s, m = force_over_s_and_torque(x)
    spin_abs = ca.sqrt(near_spin_sq)
    near_force, near_torque = f_over_s / (near_radius * spin_abs), near_radius * m / spin_abs
    far_slip_sq = ca.if_else(far, slip_sq, 1.0)
    f_far, m_over_t = far_force_and_torque_over_t(radius * radius * spin_sq / far_slip_sq)
    slip_abs = ca.sqrt(far_slip_sq)
    far_force, far_torque = f_far / slip_abs, radius * radius * m_over_t / slip_abs
    return ca.if_else(far, far_force, near_force), ca.if_else(far, far_torque, near_torque)


_S = ca.SX.sym("s")
_X = _S * _S
_F_NEAR, _M_NEAR = force_over_s_and_torque(_X)
_T2 = 1 / ca.if_else(_X >= FAR_SERIES_X, _X, 1.0)
_F_FAR, _M_OVER_T_FAR = far_force_and_torque_over_t(_T2)
_DISC = ca.Function(
    "disc_resultants",
    [_S],
    [
        ca.if_else(_X >= FAR_SERIES_X, _F_FAR, _S * _F_NEAR),
        ca.if_else(_X >= FAR_SERIES_X, _M_OVER_T_FAR * ca.sqrt(_T2), _M_NEAR),
    ],
    ["s"],
    ["f", "m"],
)


def disc_resultants(s) -> tuple[np.ndarray, np.ndarray]:
    """f(s), m(s) of the Hertz disc for s >= 0 (numpy in, numpy out; s = inf gives the dry limit f = 1, m = 0)."""
    s_arr = np.asarray(s, dtype=float)
    if np.any(~(s_arr >= 0)):
        raise ValueError("s must be >= 0 (the slip ratio |v|/(sigma |omega|))")
    flat = s_arr.reshape(1, -1)
    with np.errstate(all="ignore"):
        f, m = _DISC.map(max(flat.shape[1], 1))(flat)
    f_arr, m_arr = np.array(f).reshape(s_arr.shape), np.array(m).reshape(s_arr.shape)
    return np.where(np.isinf(s_arr), 1.0, f_arr), np.where(np.isinf(s_arr), 0.0, m_arr)


def disc_function() -> ca.Function:
    """The CasADi Function s -> (f, m) behind `disc_resultants` (for derivative checks)."""
    return _DISC


__all__ = [
    "SMALL_SLIP_FORCE_SLOPE",
    "ZERO_SLIP_TORQUE",
    "RIM_SERIES_Q2",
    "FAR_SERIES_X",
    "disc_law_coefficients",
    "disc_resultants",
    "disc_function",
    "far_force_coefficients",
    "far_torque_coefficients",
    "rim_coefficients",
]
