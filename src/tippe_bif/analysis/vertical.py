"""Linear stability of the vertical spinning states of the top, and the spin thresholds where it changes.

The vertical spinning state: V_G = 0, symmetry axis vertical (e_zeta = +e_Z "upright", centre of mass below
the geometric centre; e_zeta = -e_Z "inverted", the top on its stem), angular velocity n e_Z.  The contact
point P is at rest, so the friction force vanishes for every law.

Linearisation.  We use the space-frame Newton-Euler equations of `tippe_bif.model.newton_euler` (regular at
theta = 0 and pi), and CasADi's AD Jacobian of their right-hand side, on a reduced state chosen so that no
trivial eigenvalue is left to be filtered numerically:
  * the position of G is cyclic: dropped;
  * the quaternion carries |q| (a gauge: R(q) = R(q/|q|)) and the phase about the symmetry axis (the top is
    axisymmetric, so the forces and torques depend on the attitude only through e_zeta).  Both are
    removed by using the horizontal components (xi, eta) of e_zeta as the attitude coordinates, with
    d e_zeta/dt = omega x e_zeta; q is rebuilt from e_zeta only to call the model's expressions;
  * the spin n = omega_Z: by the rotational symmetry about e_Z the axisymmetric perturbation delta n
    decouples from the six tilting modes (V_GX, V_GY, xi, eta, omega_X, omega_Y).  Without pivot torque
    the vertical states form a one-parameter family of equilibria, so delta n carries the trivial zero
    eigenvalue; we keep n as a parameter and linearise the six tilting equations only (`linearisation`
    also returns the 7x7 matrix so that tests can check the decoupling).

Thresholds.  max Re of the six eigenvalues is scanned in n (one mapped CasADi evaluation of the whole scan, stacked
eigenvalues and polish: `growth_rates`) and the change of sign bracketed and refined by brentq on the pointwise
`growth_rate`, so the threshold does not depend on how the scan was evaluated.  "upright": the spin above which upright spinning is linearly unstable; "inverted": the spin above
which inverted spinning is linearly stable; None where no such spin exists.

How the thresholds are defined for each law at zero slip:
  * viscous: the law is linear, the linearisation is exact.  At the threshold the linearised system has a
    purely imaginary pair +-i W (W the precession rate) that belongs to the rolling regular precessions,
    which are exact steady motions for every eps (the slip vanishes, Jellett's L is conserved); so the
    threshold is the spin at which that family meets the vertical state and does not depend on eps.
  * dry (Coulomb): not differentiable at zero slip, which is exactly the vertical state.  The threshold is
    defined as the limit delta -> 0 of the regularised law f = -v / sqrt(|v|^2 + delta^2).  Near zero slip
    the regularised law is viscous with coefficient 1/delta (eps_eff = eps/delta), so its threshold is the
    viscous one, independent of delta (tested for delta = 1e-3, 1e-4, 1e-6) -- hence the limit exists and
    equals the viscous threshold.  The linearisation describes the regularised law only in a slip band
    |v| << delta; it says nothing about finite perturbations of the unregularised Coulomb law.
  * Contensou-Zhuravlev: at a vertical spin the slip is zero but the spin is not, so the Pade force
    f = -v / (|v| + (8/3pi) rho |n|) is differentiable there, f ~ -v (3pi / (8 rho |n|)) (viscous with a
    spin-dependent coefficient); the |v| inside the pivot torque is a kink, but the pivot torque enters the
    tilting equations only multiplied by the tilt, so its kink is of second order and the regularisation
    delta (taken << rho |n|) drops out.  The pivot torque makes the spin decay at a rate O(eps), so the vertical
    state is not an equilibrium: we linearise with the spin frozen (the spin-decay equation dropped, n a
    parameter).  The threshold is that of this frozen-spin problem; the pivot torque enters it at O(eps)
    (there is no Jellett integral), so unlike the other two laws it may depend on eps.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.defaults import SEED_TOP
from tippe_bif.interrupt import check_interrupt, honour_interrupts
from tippe_bif.model.friction import DEFAULT_SLIP_REGULARISATION, FrictionLaw, get_friction_law
from tippe_bif.model.newton_euler import N_STATE, rhs_expressions, symbols
from tippe_bif.model.parameters import TopParameters, takes_top
from tippe_bif.model.results import ResultMapping

STATES = ("upright", "inverted")
REDUCED_NAMES = ("V_GX", "V_GY", "xi", "eta", "omega_X", "omega_Y", "omega_Z")
N_TILT = 6  # the tilting modes; omega_Z (index 6) is the spin, kept as a parameter

# n-grid of the sign scan: the thresholds of seed tops are O(1); beyond N_MAX the asymptotic (gyroscopic)
# regime is reached and no further change of sign is expected.
N_MIN, N_MAX, N_SCAN = 1e-2, 1e2, 241


def _quat_mul_sx(a, b):
    a0, av = a[0], a[1:4]
    b0, bv = b[0], b[1:4]
    return ca.vertcat(a0 * b0 - ca.dot(av, bv), a0 * bv + b0 * av + ca.cross(av, bv))


def _reduced_field(model: str, state: str):
    """SX of the reduced field on z = REDUCED_NAMES (the side `state` of the sphere), split at the friction law.

    Returns (z, p, delta, f, dz, slip, traction, law_at): dz(z, f) is the field with the friction force per unit N
    replaced by the free symbol f (the pivot torque is the law's own), slip = v_P(z) and traction the law's
    force at that slip (law_at(s) the law at a slip s, same spin); the true field is dz(z, traction(z)).  Splitting there lets `tilt_eigenvalues` treat
    a stiff law (dry, coefficient 1/delta) without losing the slow eigenvalues in rounding.
    """
    if state not in STATES:
        raise AnalysisError(f"state must be one of {STATES}; got {state!r}", "state")
    law = get_friction_law(model)
    _, p, delta = symbols()
    z = ca.SX.sym("z", len(REDUCED_NAMES))
    f = ca.SX.sym("f", 2)
    v_x, v_y, xi, eta = z[0], z[1], z[2], z[3]
    omega = z[4:7]
    c = ca.sqrt(1 - xi * xi - eta * eta)
    if state == "upright":
        e_zeta = ca.vertcat(xi, eta, c)
        # unnormalised quaternion of the shortest rotation e_z -> e_zeta: (1 + e_z.e_zeta, e_z x e_zeta)
        q = ca.vertcat(1 + c, -eta, xi, 0)
    else:
        e_zeta = ca.vertcat(xi, eta, -c)
        flip = ca.DM([0.0, 1.0, 0.0, 0.0])  # half turn about X: e_z -> -e_Z
        q = _quat_mul_sx(ca.vertcat(1 + c, eta, -xi, 0), flip)  # then the shortest rotation -e_Z -> e_zeta
    x = ca.vertcat(0, 0, v_x, v_y, q, omega)
    assert x.shape[0] == N_STATE
    seen = {}

    def split_law(slip_x, slip_y, spin, rho, dlt):
        fx, fy, pivot = law(slip_x, slip_y, spin, rho, dlt)
        seen["slip"], seen["traction"] = ca.vertcat(slip_x, slip_y), ca.vertcat(fx, fy)
        # the law at an independent slip symbol (same spin), to differentiate the law alone
        seen["law_at"] = lambda sl: ca.vertcat(*law(sl[0], sl[1], spin, rho, dlt)[:2])
        return f[0], f[1], pivot

    rhs, _normal, _power = rhs_expressions(FrictionLaw("split", "split", split_law, law.has_pivot_torque), x, p, delta)
    d_e = ca.cross(omega, e_zeta)
    dz = ca.vertcat(rhs[2], rhs[3], d_e[0], d_e[1], rhs[8], rhs[9], rhs[10])
    return z, p, delta, f, dz, seen["slip"], seen["traction"], seen["law_at"], e_zeta, q


_JAC_CACHE: dict = {}


def _jacobian_function(model: str, state: str) -> ca.Function:
    """(z, p, delta) -> (dz, J, A, B, C, K): J = A - B K C, A = d dz/dz at fixed f, B = d dz/df, C = d v_P/dz,
    K = -d traction / d v_P (2x2)."""
    key = (get_friction_law(model).name, state)
    if key not in _JAC_CACHE:
        z, p, delta, f, dz_f, slip, traction, law_at, _e, _q = _reduced_field(model, state)
        dz = ca.substitute(dz_f, f, traction)
        s = ca.SX.sym("s", 2)
        trac_s = law_at(s)
        a_mat = ca.substitute(ca.jacobian(dz_f, z), f, traction)
        b_mat = ca.substitute(ca.jacobian(dz_f, f), f, traction)
        k_mat = ca.substitute(-ca.jacobian(trac_s, s), s, slip)
        _JAC_CACHE[key] = ca.Function(
            f"vertical_jac_{key[0]}_{state}",
            [z, p, delta],
            [dz, ca.jacobian(dz, z), a_mat, b_mat, ca.jacobian(slip, z), k_mat],
            ["z", "p", "delta"],
            ["dz", "J", "A", "B", "C", "K"],
        )
    return _JAC_CACHE[key]


def _params(lam, alpha, mu, rho, eps) -> list[float]:
    return TopParameters(lam=lam, alpha=alpha, mu=mu, rho=rho, eps=eps).vector()


def _evaluate(model, n, state, lam, alpha, mu, rho, eps, delta):
    check_interrupt()  # called once per scan point of the threshold search
    fn = _jacobian_function(model, state)
    z0 = np.zeros(len(REDUCED_NAMES))
    z0[6] = float(n)
    return [np.array(v) for v in fn(z0, _params(lam, alpha, mu, rho, eps), float(delta))]


_MAPPED_CACHE: dict = {}


def _evaluate_scan(model, spins, state, lam, alpha, mu, rho, eps, delta):
    """(J, A, B, C, K) at every spin of `spins` in one mapped CasADi call, each stacked along a first axis of len(spins).

    The map evaluates the same SX instructions as `_evaluate` at each point, so every entry is bit-identical.
    """
    check_interrupt()
    fn = _jacobian_function(model, state)
    count = len(spins)
    key = (fn.name(), count)
    if key not in _MAPPED_CACHE:
        _MAPPED_CACHE[key] = fn.map(count)
    z = np.zeros((len(REDUCED_NAMES), count))
    z[6] = spins
    params = np.repeat(np.reshape(_params(lam, alpha, mu, rho, eps), (-1, 1)), count, axis=1)
    outputs = _MAPPED_CACHE[key](z, params, np.full((1, count), float(delta)))
    stacked = []
    for value in outputs[1:]:
        block = np.array(value)  # rows x (count * cols): the per-point matrices side by side
        rows = block.shape[0]
        stacked.append(block.reshape(rows, count, -1).transpose(1, 0, 2))
    return stacked


def linearisation(
    model,
    n,
    *,
    state="upright",
    lam,
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    eps=SEED_TOP["eps"],
    delta=DEFAULT_SLIP_REGULARISATION,
):
    """(J6, J7, f7): the 6x6 Jacobian of the tilting modes, the full 7x7 reduced Jacobian, and the reduced
    field at the vertical state spinning at n (f7 vanishes except, for Contensou, its last entry: the spin decay)."""
    dz, j7, *_ = _evaluate(model, n, state, lam, alpha, mu, rho, eps, delta)
    return j7[:N_TILT, :N_TILT], j7, dz.ravel()


def _polish(s, a, b, c, k_inv, iters=8):
    """Newton on h(s) = det(K^-1 - C (A - s)^-1 B), whose roots are the eigenvalues of A - B K C.

    For a stiff law (K ~ 1/delta) the QR eigenvalues of J carry an absolute error ~ 1e-16 |J| ~ 1e-16/delta,
    far more than the O(delta) real parts of the slow modes; h is O(1) and resolves them to rounding.
    """
    eye = np.eye(a.shape[0])
    s0 = s
    for _ in range(iters):
        try:
            r = np.linalg.solve(a - s * eye, b)
            m = k_inv - c @ r
            dm = -c @ np.linalg.solve(a - s * eye, r)
        except np.linalg.LinAlgError:
            return s0
        h = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
        dh = dm[0, 0] * m[1, 1] + m[0, 0] * dm[1, 1] - dm[0, 1] * m[1, 0] - m[0, 1] * dm[1, 0]
        if dh == 0:
            break
        step = h / dh
        s = s - step
        if abs(step) <= 1e-15 * (1 + abs(s)):
            break
    # a Newton run that wandered off belongs to another eigenvalue: keep the QR value then
    return s if abs(s - s0) <= 1e-6 * (1 + abs(s0)) else s0


def tilt_eigenvalues(
    model,
    n,
    *,
    state="upright",
    lam,
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    eps=SEED_TOP["eps"],
    delta=DEFAULT_SLIP_REGULARISATION,
    polish=True,
) -> np.ndarray:
    """Eigenvalues of the six tilting modes at the vertical state spinning at n (each polished by `_polish`)."""
    _dz, j7, a7, b7, c7, k = _evaluate(model, n, state, lam, alpha, mu, rho, eps, delta)
    sl = slice(0, N_TILT)
    ev = np.linalg.eigvals(j7[sl, sl])
    if not polish or eps == 0:
        return ev
    a, b, c = a7[sl, sl], b7[sl, :], c7[:, sl]
    k_inv = np.linalg.inv(k)
    return np.array([_polish(complex(s), a, b, c, k_inv) for s in ev])


def growth_rate(model, n, **kw) -> float:
    """max Re of the tilting eigenvalues: > 0 unstable, < 0 asymptotically stable."""
    return float(np.max(tilt_eigenvalues(model, n, **kw).real))


def _polish_many(s, a, b, c, k_inv, iters=8):
    """`_polish` on many eigenvalues at once: s (m,), a (m,6,6), b (m,6,2), c (m,2,6), k_inv (m,2,2).

    Each entry runs the same Newton steps as `_polish` (an entry stops updating where `_polish` would stop), with
    numpy's stacked solves; should a stacked solve meet a singular matrix, the entries are polished one by one.
    """
    eye = np.eye(a.shape[-1])
    s0 = s.copy()
    s = s.copy()
    active = np.ones(len(s), dtype=bool)
    for _ in range(iters):
        idx = np.nonzero(active)[0]
        if len(idx) == 0:
            break
        shifted = a[idx] - s[idx, None, None] * eye
        try:
            r = np.linalg.solve(shifted, b[idx])
            dr = np.linalg.solve(shifted, r)
        except np.linalg.LinAlgError:
            return np.array([_polish(complex(v), a[i], b[i], c[i], k_inv[i], iters) for i, v in enumerate(s0)])
        m = k_inv[idx] - c[idx] @ r
        dm = -c[idx] @ dr
        h = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
        dh = dm[:, 0, 0] * m[:, 1, 1] + m[:, 0, 0] * dm[:, 1, 1] - dm[:, 0, 1] * m[:, 1, 0] - m[:, 0, 1] * dm[:, 1, 0]
        zero = dh == 0
        step = np.divide(h, dh, out=np.zeros_like(h), where=~zero)
        moved = idx[~zero]
        s[moved] = s[moved] - step[~zero]
        done = zero.copy()
        done[~zero] = np.abs(step[~zero]) <= 1e-15 * (1 + np.abs(s[moved]))
        active[idx[done]] = False
    return np.where(np.abs(s - s0) <= 1e-6 * (1 + np.abs(s0)), s, s0)


def growth_rates(
    model,
    spins,
    *,
    state="upright",
    lam,
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    eps=SEED_TOP["eps"],
    delta=DEFAULT_SLIP_REGULARISATION,
) -> np.ndarray:
    """`growth_rate` at every spin of `spins`: one mapped CasADi call, stacked eigenvalues and polish."""
    spins = np.asarray(spins, dtype=float)
    j7, a7, b7, c7, k = _evaluate_scan(model, spins, state, lam, alpha, mu, rho, eps, delta)
    sl = slice(0, N_TILT)
    ev = np.linalg.eigvals(j7[:, sl, sl])
    if eps != 0:
        count = len(spins)
        point = np.repeat(np.arange(count), N_TILT)
        k_inv = np.linalg.inv(k)
        flat = _polish_many(
            ev.ravel().astype(complex), a7[:, sl, sl][point], b7[:, sl, :][point], c7[:, :, sl][point], k_inv[point]
        )
        ev = flat.reshape(count, N_TILT)
    return np.max(ev.real, axis=1)


def rolling_family_vertical_spins(lam, alpha=SEED_TOP["alpha"]) -> dict:
    """Closed form: where the rolling regular precessions W^2 = 1/((1-lam) cos Theta + lam alpha) meet the vertical.

    Theta -> 0:  W0^2 = 1/(1 - lam + lam alpha), spin |Omega_z0| = |W0 - 1/W0|/lam = (1 - alpha) |W0|;
    Theta -> pi: Wpi^2 = 1/(lam (1 + alpha) - 1), spin |Omega_z0| = |Wpi + 1/Wpi|/lam = (1 + alpha) |Wpi|.
    Returns {"upright": (n0, W0) or None, "inverted": (npi, Wpi) or None} with W > 0 (the precession rate).
    """
    out = {}
    d0 = 1 - lam + lam * alpha
    out["upright"] = ((1 - alpha) / np.sqrt(d0), 1 / np.sqrt(d0)) if d0 > 0 else None
    dpi = lam * (1 + alpha) - 1
    out["inverted"] = ((1 + alpha) / np.sqrt(dpi), 1 / np.sqrt(dpi)) if dpi > 0 else None
    return out


def _threshold(model, state, kw, n_min=N_MIN, n_max=N_MAX, n_scan=N_SCAN, xtol=1e-12):
    grid = np.geomspace(n_min, n_max, n_scan)
    g = growth_rates(model, grid, state=state, **kw)
    # Tilting modes can be exactly neutral (Re = 0 to rounding); only a definite sign counts.
    tol = 1e-12 * max(1.0, float(np.max(np.abs(g))))
    sign = np.where(g > tol, 1, np.where(g < -tol, -1, 0))
    want_above = 1 if state == "upright" else -1  # upright: unstable above; inverted: stable above
    if sign[-1] != want_above:
        return None
    # the last change of sign: the spin above which the state keeps the asymptotic behaviour
    k = len(grid) - 1
    while k > 0 and sign[k - 1] == want_above:
        k -= 1
    if k == 0:
        return float("nan")  # the asymptotic behaviour already at n_min: no threshold in the scanned range
    # bracket from the last scan point of definite opposite sign: a scan point can land exactly on the
    # threshold, where the growth rate is zero to rounding and has no usable sign
    below = np.nonzero(sign[:k] == -want_above)[0]
    if len(below) == 0:
        return float("nan")  # only neutral scan points below: no bracketed change of stability
    a, b = grid[below[-1]], grid[k]
    from scipy.optimize import brentq  # here, not at import: scipy.optimize costs ~0.8 s of every CLI start

    return float(
        brentq(
            lambda n: growth_rate(model, n, state=state, **kw),
            a,
            b,
            xtol=xtol,
            rtol=4 * np.finfo(float).eps,
            maxiter=500,
        )
    )


# The regularised dry law is, to first order at zero slip, viscous with coefficient 1/delta, so every
# delta > 0 gives the same threshold (the limit delta -> 0).  The slow growth rates are O(delta), though, so at
# delta = 1e-6 rounding limits the threshold to ~1e-9; delta = 1e-3 resolves it to ~1e-12.
DRY_THRESHOLD_DELTA = 1e-3


@takes_top
@honour_interrupts()
def vertical_thresholds(model, *, lam, alpha, mu, rho, eps, delta=None) -> VerticalThresholds:
    """`VerticalThresholds`: .upright, the spin above which upright spinning is unstable, and .inverted, the spin
    above which inverted spinning is stable, dimensionless (units sqrt(mga/A)); None where no such spin exists.
    Read also as the dict it used to be: th["upright"], th.get("inverted").

    delta: the slip regularisation; None = DRY_THRESHOLD_DELTA for the dry law (any delta gives its
    delta -> 0 limit, this one is best conditioned), DEFAULT_SLIP_REGULARISATION otherwise.
    See the module docstring for how the linearisation is done and how the threshold is defined for the dry
    (delta -> 0 limit of the regularised law) and Contensou (spin frozen) laws.
    """
    if delta is None:
        delta = DRY_THRESHOLD_DELTA if get_friction_law(model).name == "dry" else DEFAULT_SLIP_REGULARISATION
    kw = dict(lam=lam, alpha=alpha, mu=mu, rho=rho, eps=eps, delta=delta)
    return VerticalThresholds(**{state: _threshold(model, state, kw) for state in STATES})


@dataclass(frozen=True, eq=False)
class VerticalThresholds(ResultMapping):
    """The spin thresholds of the vertical states (`vertical_thresholds`); None where there is none."""

    upright: float | None
    inverted: float | None


__all__ = [
    "STATES",
    "REDUCED_NAMES",
    "linearisation",
    "tilt_eigenvalues",
    "growth_rate",
    "growth_rates",
    "rolling_family_vertical_spins",
    "vertical_thresholds",
]
