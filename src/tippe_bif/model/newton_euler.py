"""Newton-Euler equations of the top in the space frame: an Euler-angle-free second formulation.

This is the same body as `tippe_bif.model.equations` (a sphere of radius R = 1, centre of mass G on the
symmetry axis at G = O - alpha e_zeta, touching the plane at P = O - e_Z), written without Euler angles:

    state x = (X_G, Y_G, V_GX, V_GY, q_w, q_x, q_y, q_z, omega_X, omega_Y, omega_Z)      (N_STATE = 11)

  * (X_G, Y_G), (V_GX, V_GY): horizontal position and velocity of G in the space frame OXYZ (Z up).  The
    vertical motion of G is not a state: the contact constraint "O stays at height 1" fixes
    Z_G = 1 - alpha e_zeta.e_Z and V_GZ = -alpha e_Z.(omega x e_zeta).
  * q: the attitude quaternion (scalar first) taking body vectors to space vectors, v_space = q v_body q*,
    body z = the symmetry axis, so e_zeta = R(q) e_z.  R(q) is evaluated in its homogeneous form divided
    by |q|^2, i.e. R(q) = R(q/|q|) exactly, so a drift of |q| never changes the physics.
  * omega: the angular velocity in the SPACE frame.

There is no coordinate singularity anywhere on SO(3): the model integrates through the upright
(theta = 0) and inverted (theta = pi) attitudes, where the Euler-angle model divides by sin(theta).

Dimensionless units (the seed's): length R, time T = sqrt(A/(m g a)).  The force unit m R / T^2 equals
m g * (mu alpha), the torque unit A / T^2 equals m g a = m g R alpha.  Hence with forces written in units of
m g (N the normal force, eps N traction the friction of `tippe_bif.model.friction`):

    mu dV_G/dtau          = (1/alpha) [ (N - 1) e_Z + eps N f ]          (mass mu, gravity -(1/alpha) e_Z)
    d(I omega)/dtau       = (1/alpha) r_GP x (N e_Z + eps N f) + (eps/alpha) N pivot e_Z
    I = R diag(1, 1, lam) R^T = 1 + (lam - 1) e_zeta e_zeta^T,   I^-1 = 1 + (1/lam - 1) e_zeta e_zeta^T
    r_GP = P - G = alpha e_zeta - e_Z
    dq/dtau               = 1/2 (0, omega) (x) q  +  gamma (1 - |q|^2) q

so that I domega/dtau = M - omega x (I omega).  The friction law is called with the slip velocity
v_P = v_G + omega x r_GP in (X, Y) components (its Z component vanishes identically by the constraint) and
the spin omega.e_Z.

The normal force.  The constraint Z_O = 1 gives a_GZ = -alpha e_Z.(domega x e_zeta + omega x (omega x e_zeta)).
Every friction law is proportional to N, so domega = N b + c with b = I^-1 m1 (m1 the contact torque per unit
N) and c = -I^-1 (omega x I omega); the vertical Newton equation mu a_GZ = (N - 1)/alpha is then linear in N:

    N = (1 - mu alpha^2 e_Z.(c x e_zeta + omega x (omega x e_zeta))) / (1 + mu alpha^2 e_Z.(b x e_zeta)).

Quaternion norm.  The exact flow keeps |q| = 1; numerically it drifts.  Two independent safeguards, neither
of which alters the motion: (i) the radial term gamma (1 - |q|^2) q (gamma = QUATERNION_STABILISATION)
pulls |q| back to 1 exponentially and is orthogonal to the physical (tangential) flow; (ii)
`tippe_bif.analysis.simulation.simulate_newton_euler` renormalises q at every chunk boundary.  Since R(q) only depends on q/|q|, the
motion of the body does not depend on either.

Invariants (the same quantities as `equations.invariant_expressions`, so they are directly comparable):
    E       = 1/2 [mu |v_G|^2 (with V_GZ) + omega.I omega] - e_zeta.e_Z
    u       = lam omega.e_zeta                  (axial angular momentum about G, units of A/T)
    upsilon = e_Z.(I omega)                     (vertical angular momentum about G)
    L       = upsilon - alpha u                 (Jellett's integral)
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from tippe_bif.model.equations import FullModel, build_model
from tippe_bif.model.friction import FrictionLaw, get_friction_law

STATE_NAMES = ("X_G", "Y_G", "V_GX", "V_GY", "q_w", "q_x", "q_y", "q_z", "omega_X", "omega_Y", "omega_Z")
PARAM_NAMES = ("lam", "alpha", "mu", "rho", "eps")
N_STATE = len(STATE_NAMES)
QUATERNION = slice(4, 8)
OMEGA = slice(8, 11)

# Rate (in 1/time units) at which the radial term restores |q| = 1; it does not touch the physical motion.
QUATERNION_STABILISATION = 1.0
# Rate at which the stick phase's constraint stabilisation pulls a numerical slip drift back to 0 (see
# rolling_expressions); like the quaternion term it vanishes on the exact motion.
ROLLING_STABILISATION = 1.0


# ----------------------------------------------------------------------------------------------------------
# Symbolic kinematics
# ----------------------------------------------------------------------------------------------------------
def symbols():
    """Fresh CasADi symbols (x, p, delta) with the shapes the Functions of this module take."""
    x = ca.SX.sym("x", N_STATE)
    p = ca.SX.sym("p", len(PARAM_NAMES))
    delta = ca.SX.sym("delta")
    return x, p, delta


def attitude_matrix(q):
    """R(q/|q|) from a (not necessarily unit) quaternion q = (w, x, y, z), as a 3x3 SX (or DM) matrix."""
    w, qx, qy, qz = q[0], q[1], q[2], q[3]
    n2 = w * w + qx * qx + qy * qy + qz * qz
    rows = [
        [w * w + qx * qx - qy * qy - qz * qz, 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)],
        [2 * (qx * qy + w * qz), w * w - qx * qx + qy * qy - qz * qz, 2 * (qy * qz - w * qx)],
        [2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), w * w - qx * qx - qy * qy + qz * qz],
    ]
    return ca.vertcat(*[ca.horzcat(*r) for r in rows]) / n2


def symmetry_axis(q):
    """e_zeta = R(q) e_z in space (third column of R(q/|q|))."""
    return attitude_matrix(q)[:, 2]


@dataclass(frozen=True)
class _Kinematics:
    e_zeta: ca.SX
    omega: ca.SX
    v_g: ca.SX  # 3-vector, vertical component from the constraint
    r_gp: ca.SX
    slip: ca.SX  # v_P, 3-vector with zero Z component (identically, by the constraint)
    spin: ca.SX


def _kinematics(x, alpha) -> _Kinematics:
    e_Z = ca.DM([0.0, 0.0, 1.0])
    q = x[QUATERNION]
    omega = x[OMEGA]
    e_zeta = symmetry_axis(q)
    v_gz = -alpha * ca.cross(omega, e_zeta)[2]
    v_g = ca.vertcat(x[2], x[3], v_gz)
    r_gp = alpha * e_zeta - e_Z
    slip = v_g + ca.cross(omega, r_gp)
    return _Kinematics(e_zeta, omega, v_g, r_gp, slip, omega[2])


def rhs_expressions(law: FrictionLaw, x, p, delta):
    """Right-hand side dx/dtau, the normal force N and the friction power dE/dtau, as SX of (x, p, delta)."""
    lam, alpha, mu, rho, eps = ca.vertsplit(p)
    e_Z = ca.DM([0.0, 0.0, 1.0])
    kin = _kinematics(x, alpha)
    e_zeta, omega = kin.e_zeta, kin.omega
    # slip[0], slip[1] are the X, Y components; slip[2] == 0 identically (not simplified away, harmless)
    fX, fY, pivot = law(kin.slip[0], kin.slip[1], kin.spin, rho, delta)
    f = ca.vertcat(fX, fY, 0)

    inertia = ca.DM.eye(3) + (lam - 1) * ca.mtimes(e_zeta, e_zeta.T)
    inv_inertia = ca.DM.eye(3) + (1 / lam - 1) * ca.mtimes(e_zeta, e_zeta.T)

    # contact force per unit N in the seed's force units: (e_Z + eps f)/alpha; torque about G per unit N:
    m1 = (ca.cross(kin.r_gp, e_Z + eps * f) + eps * pivot * e_Z) / alpha
    b = ca.mtimes(inv_inertia, m1)
    c = -ca.mtimes(inv_inertia, ca.cross(omega, ca.mtimes(inertia, omega)))
    centripetal = ca.cross(omega, ca.cross(omega, e_zeta))
    normal = (1 - mu * alpha**2 * (ca.cross(c, e_zeta)[2] + centripetal[2])) / (
        1 + mu * alpha**2 * ca.cross(b, e_zeta)[2]
    )

    d_omega = normal * b + c
    d_v = eps * normal * f / (mu * alpha)

    q = x[QUATERNION]
    qw, qv = q[0], q[1:4]
    dq = 0.5 * ca.vertcat(-ca.dot(omega, qv), qw * omega + ca.cross(omega, qv))
    dq = dq + QUATERNION_STABILISATION * (1 - ca.dot(q, q)) * q

    rhs = ca.vertcat(x[2], x[3], d_v[0], d_v[1], dq, d_omega)
    power = (eps / alpha) * normal * (fX * kin.slip[0] + fY * kin.slip[1] + pivot * kin.spin)
    return rhs, normal, power


def rolling_expressions(x, p, stabilisation=ROLLING_STABILISATION):
    """The stick phase of dry friction: (rhs, N, f_req) of the rolling motion, as SX of (x, p).

    The contact point is held at rest and the contact force is whatever that needs.  With the force written as
    (Phi_X, Phi_Y, N) in units of m g (Phi = eps N f the friction force, f its traction per unit normal force),
    every acceleration is linear in it:

        mu a_G = (1/alpha) (Phi_X, Phi_Y, N - 1),   I d_omega = (1/alpha) r_GP x (Phi, N) - omega x I omega,
        d v_P/dt = a_G + d_omega x r_GP + alpha omega x (omega x e_zeta),

    so the three conditions d v_P/dt = -stabilisation (v_PX, v_PY, 0) (the Z row is the height constraint) are a
    3x3 linear system for (Phi, N), solved exactly (no iteration).  The stabilisation term pulls a numerical drift
    of v_P back to 0 (Baumgarte); on the constraint (v_P = 0) it vanishes and the motion is the exact rolling one.
    f_req = Phi/(eps N) is the traction the rolling needs: Coulomb friction can carry it iff |f_req| <= 1.
    """
    lam, alpha, mu, _rho, eps = ca.vertsplit(p)
    e_Z = ca.DM([0.0, 0.0, 1.0])
    kin = _kinematics(x, alpha)
    e_zeta, omega = kin.e_zeta, kin.omega
    force = ca.SX.sym("contact_force", 3)  # (Phi_X, Phi_Y, N), units of m g
    inertia = ca.DM.eye(3) + (lam - 1) * ca.mtimes(e_zeta, e_zeta.T)
    inv_inertia = ca.DM.eye(3) + (1 / lam - 1) * ca.mtimes(e_zeta, e_zeta.T)
    d_omega = ca.mtimes(inv_inertia, ca.cross(kin.r_gp, force) / alpha - ca.cross(omega, ca.mtimes(inertia, omega)))
    a_g = (force - e_Z) / (mu * alpha)
    slip_rate = a_g + ca.cross(d_omega, kin.r_gp) + alpha * ca.cross(omega, ca.cross(omega, e_zeta))
    target = -stabilisation * ca.vertcat(kin.slip[0], kin.slip[1], 0)
    residual = slip_rate - target  # affine in the force
    jac = ca.jacobian(residual, force)
    solved = -ca.solve(jac, ca.substitute(residual, force, ca.DM.zeros(3)))
    d_omega = ca.substitute(d_omega, force, solved)
    a_g = ca.substitute(a_g, force, solved)
    normal = solved[2]
    traction = solved[:2] / (eps * normal)

    q = x[QUATERNION]
    qw, qv = q[0], q[1:4]
    dq = 0.5 * ca.vertcat(-ca.dot(omega, qv), qw * omega + ca.cross(omega, qv))
    dq = dq + QUATERNION_STABILISATION * (1 - ca.dot(q, q)) * q
    rhs = ca.vertcat(x[2], x[3], a_g[0], a_g[1], dq, d_omega)
    return rhs, normal, traction


def slip_expression(x, p):
    """v_P in (X, Y) components: the velocity of the material point of the body at the contact."""
    kin = _kinematics(x, p[1])
    return kin.slip[:2]


def invariant_expressions(x, p):
    """Energy E, axial momentum u = lam omega.e_zeta, vertical momentum upsilon, Jellett's L = upsilon - alpha u."""
    lam, alpha, mu, _rho, _eps = ca.vertsplit(p)
    kin = _kinematics(x, alpha)
    e_zeta, omega = kin.e_zeta, kin.omega
    axial = ca.dot(omega, e_zeta)
    i_omega = omega + (lam - 1) * axial * e_zeta
    energy = 0.5 * (mu * ca.dot(kin.v_g, kin.v_g) + ca.dot(omega, i_omega)) - e_zeta[2]
    u = lam * axial
    upsilon = i_omega[2]
    return energy, u, upsilon, upsilon - alpha * u


# ----------------------------------------------------------------------------------------------------------
# Functions
# ----------------------------------------------------------------------------------------------------------
# Same Functions as the Euler-angle model (rhs, normal, power, invariants, jacobian), x as in STATE_NAMES.
NewtonEulerModel = FullModel


_CACHE: dict[str, NewtonEulerModel] = {}


def newton_euler_model(model: str | FrictionLaw) -> NewtonEulerModel:
    """The Newton-Euler Functions for a friction law (by name or FrictionLaw); cached per law."""
    law = get_friction_law(model)
    if law.name not in _CACHE or _CACHE[law.name].law is not law:
        x, p, delta = symbols()
        _CACHE[law.name] = build_model(law, x, p, delta, rhs_expressions, invariant_expressions, prefix="ne_")
    return _CACHE[law.name]


# ----------------------------------------------------------------------------------------------------------
# Conversions (numpy)
# ----------------------------------------------------------------------------------------------------------
def _quat_mul(a, b):
    a0, av = a[0], np.asarray(a[1:])
    b0, bv = b[0], np.asarray(b[1:])
    return np.concatenate([[a0 * b0 - av @ bv], a0 * bv + b0 * av + np.cross(av, bv)])


def rotation_matrices(q) -> np.ndarray:
    """numpy R(q/|q|) for one quaternion (shape (4,) -> (3, 3)) or many (shape (n, 4) -> (n, 3, 3))."""
    q = np.asarray(q, dtype=float)
    w, qx, qy, qz = np.moveaxis(q, -1, 0)
    n2 = w * w + qx * qx + qy * qy + qz * qz
    rot = np.stack(
        [
            np.stack([w * w + qx * qx - qy * qy - qz * qz, 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)], -1),
            np.stack([2 * (qx * qy + w * qz), w * w - qx * qx + qy * qy - qz * qz, 2 * (qy * qz - w * qx)], -1),
            np.stack([2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), w * w - qx * qx - qy * qy + qz * qz], -1),
        ],
        -2,
    )
    return rot / n2[..., None, None]


def quaternion_from_euler(theta, psi, phi):
    """Unit quaternion of R = Rz(psi) Rx(theta) Rz(phi), the convention of equations.py (e_x = line of nodes)."""
    qz_psi = np.array([np.cos(psi / 2), 0.0, 0.0, np.sin(psi / 2)])
    qx_theta = np.array([np.cos(theta / 2), np.sin(theta / 2), 0.0, 0.0])
    qz_phi = np.array([np.cos(phi / 2), 0.0, 0.0, np.sin(phi / 2)])
    return _quat_mul(_quat_mul(qz_psi, qx_theta), qz_phi)


def from_euler_state(x_euler, lam=None, position=(0.0, 0.0)):
    """Newton-Euler state of the motion given by an Euler-angle state of `equations.py`.

    x_euler = (V_GX, V_GY, Omega_x, Omega_y, Omega_z, theta, psi, phi).  The space angular velocity is
    omega = Omega_x e_x + Omega_y e_y + Omega_z e_zeta with the semifixed basis e_x = (cos psi, sin psi, 0),
    e_y = (-sin psi cos theta, cos psi cos theta, sin theta), e_zeta = (sin psi sin theta, -cos psi sin theta,
    cos theta).  The Euler state carries no position, so the horizontal position of G is `position`.
    `lam` is accepted for interface symmetry with momentum-based states but not needed: this state carries
    omega itself, not I omega.
    """
    v_x, v_y, om_x, om_y, om_z, theta, psi, phi = (float(v) for v in np.asarray(x_euler, dtype=float).ravel())
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(psi), np.cos(psi)
    e_x = np.array([cp, sp, 0.0])
    e_y = np.array([-sp * ct, cp * ct, st])
    e_zeta = np.array([sp * st, -cp * st, ct])
    omega = om_x * e_x + om_y * e_y + om_z * e_zeta
    q = quaternion_from_euler(theta, psi, phi)
    return np.concatenate([[float(position[0]), float(position[1]), v_x, v_y], q, omega])


def to_euler_angles(x_ne, unwrap=True):
    """Euler-angle state(s) (V_GX, V_GY, Omega_x, Omega_y, Omega_z, theta, psi, phi) of Newton-Euler state(s).

    For comparisons with `equations.py` only: psi and phi are undefined at sin(theta) = 0, where this map is
    singular (the Newton-Euler state is not).  x_ne is one state (shape (11,)) or a trajectory (shape (n, 11));
    for a trajectory psi and phi are unwrapped along the rows (unless unwrap=False), like the continuous
    angles the Euler-angle integration produces; single states give psi, phi in (-pi, pi].
    """
    xs = np.atleast_2d(np.asarray(x_ne, dtype=float))
    rot = rotation_matrices(xs[:, QUATERNION])
    e_zeta = rot[:, :, 2]
    theta = np.arctan2(np.hypot(e_zeta[:, 0], e_zeta[:, 1]), e_zeta[:, 2])
    psi = np.arctan2(e_zeta[:, 0], -e_zeta[:, 1])
    phi = np.arctan2(rot[:, 2, 0], rot[:, 2, 1])  # third row of Rz Rx Rz: (s_theta s_phi, s_theta c_phi, c_theta)
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(psi), np.cos(psi)
    omega = xs[:, OMEGA]
    om_x = omega[:, 0] * cp + omega[:, 1] * sp
    om_y = -omega[:, 0] * sp * ct + omega[:, 1] * cp * ct + omega[:, 2] * st
    om_z = np.einsum("ij,ij->i", omega, e_zeta)
    out = np.column_stack([xs[:, 2], xs[:, 3], om_x, om_y, om_z, theta, psi, phi])
    if xs.shape[0] > 1 and unwrap:
        out[:, 6] = np.unwrap(out[:, 6])
        out[:, 7] = np.unwrap(out[:, 7])
    return out[0] if np.ndim(x_ne) == 1 else out


def param_vector(params):
    if hasattr(params, "vector"):
        return list(params.vector()), params.as_dict()
    vec = [float(v) for v in params]
    if len(vec) != len(PARAM_NAMES):
        raise ValueError(f"params must be a TopParameters or a sequence {PARAM_NAMES}; got {params!r}")
    return vec, dict(zip(PARAM_NAMES, vec))


__all__ = [
    "STATE_NAMES",
    "PARAM_NAMES",
    "N_STATE",
    "QUATERNION_STABILISATION",
    "NewtonEulerModel",
    "newton_euler_model",
    "rhs_expressions",
    "invariant_expressions",
    "rolling_expressions",
    "slip_expression",
    "ROLLING_STABILISATION",
    "attitude_matrix",
    "symmetry_axis",
    "rotation_matrices",
    "quaternion_from_euler",
    "from_euler_state",
    "to_euler_angles",
    "param_vector",
]
