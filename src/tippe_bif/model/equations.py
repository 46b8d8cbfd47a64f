"""Full dimensionless equations of motion of the top on the plane, in Euler angles (the seed's (2.1), corrected).

State x = (V_GX, V_GY, Omega_x, Omega_y, Omega_z, theta, psi, phi): horizontal velocity of the centre of mass
G in the space frame, angular velocity in the semifixed frame Gxyz (x along the line of nodes, z along the
symmetry axis), and the Euler angles (nutation theta, precession psi, proper rotation phi).  Parameters
p = (lam, alpha, mu, rho, eps) and the dry-friction regularisation delta are symbols, so one CasADi Function
serves every top.

Geometry: the geometric centre O sits at height R = 1, G = O - alpha e_zeta, the contact point P = O - e_Z, so
r_GP = alpha e_zeta - e_Z.  The normal force N (units of mg) follows from the vertical motion of G,
N = 1 + mu alpha^2 (Omega_x^2 cos theta + dOmega_x/dt sin theta), and since dOmega_x/dt itself contains the
friction torque (proportional to N for all our laws), N is the solution of a linear equation.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from tippe_bif.model.friction import DEFAULT_SLIP_REGULARISATION, FrictionLaw, get_friction_law

STATE_NAMES = ("V_GX", "V_GY", "Omega_x", "Omega_y", "Omega_z", "theta", "psi", "phi")
PARAM_NAMES = ("lam", "alpha", "mu", "rho", "eps")
N_STATE = len(STATE_NAMES)


@dataclass(frozen=True)
class ContactKinematics:
    """Sliding velocity of P in the horizontal basis (e_x = line of nodes, e_star = e_Z x e_x), and vertical spin."""

    slip_x: ca.SX
    slip_star: ca.SX
    spin: ca.SX


def contact_kinematics(v_gx, v_gstar, om_x, om_y, om_z, theta, alpha) -> ContactKinematics:
    """v_P = v_G + omega x r_GP, with v_G given in the rotating horizontal basis (e_x, e_star)."""
    s, c = ca.sin(theta), ca.cos(theta)
    slip_x = v_gx - (c - alpha) * om_y + s * om_z
    slip_star = v_gstar + (1 - alpha * c) * om_x
    spin = om_y * s + om_z * c
    return ContactKinematics(slip_x, slip_star, spin)


def contact_torque_per_normal(fx, fstar, pivot, theta, alpha):
    """Torque about G, in the semifixed frame, of a unit-normal-force contact: r_GP x f + pivot e_Z.

    r_GP = (0, -sin, alpha - cos), f = fx e_x + fstar e_star = (fx, fstar cos, -fstar sin).
    """
    s, c = ca.sin(theta), ca.cos(theta)
    return ((1 - alpha * c) * fstar, (alpha - c) * fx + pivot * s, s * fx + pivot * c)


def symbols():
    x = ca.SX.sym("x", N_STATE)
    p = ca.SX.sym("p", len(PARAM_NAMES))
    delta = ca.SX.sym("delta")
    return x, p, delta


def rhs_expressions(law: FrictionLaw, x, p, delta):
    """Right-hand side dx/dtau and the normal force N, as SX expressions of (x, p, delta)."""
    v_gX, v_gY, om_x, om_y, om_z, theta, psi, _phi = ca.vertsplit(x)
    lam, alpha, mu, rho, eps = ca.vertsplit(p)
    s, c = ca.sin(theta), ca.cos(theta)
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    v_gx = v_gX * cpsi + v_gY * spsi
    v_gstar = -v_gX * spsi + v_gY * cpsi

    kin = contact_kinematics(v_gx, v_gstar, om_x, om_y, om_z, theta, alpha)
    fx, fstar, pivot = law(kin.slip_x, kin.slip_star, kin.spin, rho, delta)
    mx, my, mz = contact_torque_per_normal(fx, fstar, pivot, theta, alpha)
    k = eps / alpha  # the seed's scaling: the contact force is (eps/alpha) N traction

    gyro = lam * om_z - om_y * c / s
    # dOmega_x = -gyro*om_y - N s + k N mx, with N = 1 + mu alpha^2 (om_x^2 c + dOmega_x s): linear in N.
    normal = (1 + mu * alpha**2 * (om_x**2 * c - s * gyro * om_y)) / (1 + mu * alpha**2 * s * (s - k * mx))
    d_om_x = -gyro * om_y - normal * s + k * normal * mx
    d_om_y = gyro * om_x + k * normal * my
    d_om_z = k * normal * mz / lam
    f_X = fx * cpsi - fstar * spsi
    f_Y = fx * spsi + fstar * cpsi
    d_v_gX = k * normal * f_X / mu
    d_v_gY = k * normal * f_Y / mu
    rhs = ca.vertcat(d_v_gX, d_v_gY, d_om_x, d_om_y, d_om_z, om_x, om_y / s, om_z - om_y * c / s)
    power = k * normal * (fx * kin.slip_x + fstar * kin.slip_star + pivot * kin.spin)
    return rhs, normal, power


def invariant_expressions(x, p):
    """Energy E, axial momentum u = lam Omega_z, vertical momentum upsilon, Jellett's L = upsilon - alpha u."""
    v_gX, v_gY, om_x, om_y, om_z, theta, _psi, _phi = ca.vertsplit(x)
    lam, alpha, mu, _rho, _eps = ca.vertsplit(p)
    s, c = ca.sin(theta), ca.cos(theta)
    energy = 0.5 * (mu * (v_gX**2 + v_gY**2) + (1 + mu * alpha**2 * s**2) * om_x**2 + om_y**2 + lam * om_z**2) - c
    u = lam * om_z
    upsilon = om_y * s + lam * om_z * c
    return energy, u, upsilon, upsilon - alpha * u


_CACHE: dict[str, FullModel] = {}


@dataclass(frozen=True)
class FullModel:
    """CasADi Functions of the full equations for one friction law.

    rhs(x, p, delta) -> dx/dtau;  normal(x, p, delta) -> N;  power(x, p, delta) -> dE/dtau (friction power);
    invariants(x, p) -> (E, u, upsilon, L);  jacobian(x, p, delta) -> d rhs / dx.
    """

    law: FrictionLaw
    rhs: ca.Function
    normal: ca.Function
    power: ca.Function
    invariants: ca.Function
    jacobian: ca.Function


def build_model(law: FrictionLaw, x, p, delta, rhs_fn, invariants_fn, prefix: str = "") -> FullModel:
    """The CasADi Functions of one formulation (rhs_fn, invariants_fn: its expression builders) for one law."""
    rhs, normal, power = rhs_fn(law, x, p, delta)
    energy, u, upsilon, jellett = invariants_fn(x, p)
    xpd, names = [x, p, delta], ["x", "p", "delta"]
    return FullModel(
        law=law,
        rhs=ca.Function(prefix + "rhs", xpd, [rhs], names, ["xdot"]),
        normal=ca.Function(prefix + "normal", xpd, [normal], names, ["N"]),
        power=ca.Function(prefix + "power", xpd, [power], names, ["power"]),
        invariants=ca.Function(
            prefix + "invariants", [x, p], [energy, u, upsilon, jellett], ["x", "p"], ["E", "u", "upsilon", "L"]
        ),
        jacobian=ca.Function(prefix + "rhs_jacobian", xpd, [ca.jacobian(rhs, x)], names, ["J"]),
    )


def full_model(model: str | FrictionLaw) -> FullModel:
    """The Euler-angle Functions for a friction law (by name or FrictionLaw); cached per law."""
    law = get_friction_law(model)
    if law.name not in _CACHE or _CACHE[law.name].law is not law:
        x, p, delta = symbols()
        _CACHE[law.name] = build_model(law, x, p, delta, rhs_expressions, invariant_expressions)
    return _CACHE[law.name]


def regular_precession_state(W, theta, lam, omega_x=0.0, v_g=(0.0, 0.0), psi=0.0, phi=0.0):
    """Full state of the regular precession (W, Theta) of the frictionless top (3.3)-(3.4)."""
    import math

    om_y = W * math.sin(theta)
    om_z = (W * math.cos(theta) - 1.0 / W) / lam
    return [v_g[0], v_g[1], omega_x, om_y, om_z, theta, psi, phi]


def launch_state(spin, tilt, *, psi=0.0, phi=0.0):
    """Full state of a launch: angular velocity `spin` about the symmetry axis, nutation `tilt` (rad, away
    from 0 and pi where the Euler angles are singular), centre of mass at rest."""
    return [0.0, 0.0, 0.0, 0.0, float(spin), float(tilt), float(psi), float(phi)]


__all__ = [
    "launch_state",
    "STATE_NAMES",
    "PARAM_NAMES",
    "FullModel",
    "full_model",
    "contact_kinematics",
    "contact_torque_per_normal",
    "rhs_expressions",
    "invariant_expressions",
    "regular_precession_state",
    "DEFAULT_SLIP_REGULARISATION",
]
