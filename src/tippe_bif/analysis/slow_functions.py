"""The scalar functions of the slow (W, Theta) plane that the curves are made of, as CasADi Functions.

For one friction law and z = (W, Theta) (or z = (W, Theta, lam) for continuation in lam), with the
remaining top parameters fixed numbers:

  U         slip of the contact point at the precession (its zero set: no slip)
  rolling   U / sin(Theta): the same zero set, smooth through the vertical states Theta = 0, pi
  L         Jellett's integral
  sigma     transverse index of the no-slip curve: grad(U) . G0, where G0 = d(W, Theta)/dtau per unit
            sliding traction opposing the slip.  For viscous friction the averaged field is U G0, so on
            U = 0 its Jacobian is G0 grad(U)^T and sigma is its only non-zero eigenvalue; for dry friction
            the field is sign(U) G0 and sigma < 0 says that the flow on both sides points at the curve
            (an attracting sliding set in Filippov's sense).  sigma = 0 where the no-slip curve touches a
            level curve of L: a fold of the rolling family at fixed L.
  fold      d(rolling, L)/d(W, cos Theta): zero where the no-slip curve touches a level curve of L, i.e. a
            fold of the rolling family at fixed L.  Written in cos Theta, it has no trivial zero at the
            vertical states (in Theta both curves meet Theta = 0 at right angles, a degenerate tangency)
  growth    (1/a) da/dtau / eps for an amplitude measure (on equilibria all measures share its sign)
  growth_scaled  growth * V''(Theta)^2 * W^2 * sin^2(Theta): the same zero set inside the plane, without the
            poles of the first-order rate at omega0 = 0 (where W = +-1 meets Theta = pi), at W = 0 and at
            sin(Theta) = 0 (D is proportional to sin Theta); the nutation boundaries are traced on it,
            so that the corrector can reach its tolerance right up to those singular points
  flow      (dW/dtau, dTheta/dtau) / eps
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from tippe_bif.model.averaged import averaged_expressions, check_amplitude
from tippe_bif.model.equations import contact_torque_per_normal
from tippe_bif.model.evolutionary import jellett_from_cos, precession_quantities, rolling_residual_from_cos
from tippe_bif.model.friction import get_friction_law


def _expressions(model: str, W, theta, p, amplitude: str):
    law = get_friction_law(model)
    check_amplitude(amplitude)
    lam, alpha, _mu, _rho = ca.vertsplit(p)
    pq = precession_quantities(W, theta, p)
    _mx, my, mz = contact_torque_per_normal(-1.0, 0.0, 0.0, theta, alpha)
    per_slip = ca.vertcat(mz, my * ca.sin(theta) + mz * ca.cos(theta)) / alpha  # (du, dups) per unit slip
    wt = ca.vertcat(W, theta)
    G0 = ca.solve(ca.jacobian(ca.vertcat(pq.u, pq.ups), wt), per_slip)
    sigma = ca.dot(ca.gradient(pq.slip_U, wt), G0)
    av = averaged_expressions(law, W, theta, p)
    return {
        "fold": fold_expression(W, ca.cos(theta), lam, alpha),
        "U": pq.slip_U,
        "rolling": pq.rolling_residual,
        "L": pq.jellett,
        "sigma": sigma,
        "growth": av[f"c_{amplitude}"],
        "growth_scaled": av[f"c_{amplitude}"] * pq.V2**2 * W**2 * ca.sin(theta) ** 2,
        "dW": av["W"],
        "dtheta": av["theta"],
        "spin_r": pq.spin_r,
    }


def fold_expression(W, cos_theta, lam, alpha):
    x = ca.SX.sym("x")
    w = ca.SX.sym("w")
    pair = ca.vertcat(rolling_residual_from_cos(w, x, lam, alpha), jellett_from_cos(w, x, alpha))
    det = ca.det(ca.jacobian(pair, ca.vertcat(w, x)))
    return ca.substitute(ca.substitute(det, w, W), x, cos_theta)


_VERTICAL_CACHE: dict = {}


def vertical_chart_functions(alpha):
    """Functions of y = (W, cos Theta, lam) for continuation through the vertical states: rolling, L, fold."""
    key = float(alpha)
    if key not in _VERTICAL_CACHE:
        if len(_VERTICAL_CACHE) > 64:
            _VERTICAL_CACHE.clear()
        _VERTICAL_CACHE[key] = _vertical_chart_functions(key)
    return _VERTICAL_CACHE[key]


def _vertical_chart_functions(alpha):
    y = ca.SX.sym("y", 3)
    W, x, lam = y[0], y[1], y[2]
    exprs = {
        "rolling": rolling_residual_from_cos(W, x, lam, alpha),
        "L": jellett_from_cos(W, x, alpha),
        "fold": fold_expression(W, x, lam, alpha),
    }
    return {k: ca.Function(k + "_y", [y], [ca.cse(e)]) for k, e in exprs.items()}


@dataclass
class SlowFunctions:
    """CasADi Functions of z (one vector input) for one law and fixed parameters."""

    model: str
    z_names: tuple
    fns: dict  # name -> ca.Function z -> scalar
    params: dict

    def __getitem__(self, name) -> ca.Function:
        return self.fns[name]

    def value(self, name, z) -> float:
        return float(self.fns[name](z))

    def stack(self, *names) -> ca.Function:
        z = ca.SX.sym("z", len(self.z_names))
        return ca.Function("F_" + "_".join(names), [z], [ca.vertcat(*(self.fns[n](z) for n in names))])


_CACHE: dict = {}


def slow_functions(model: str, *, lam=None, alpha, mu, rho, amplitude="paper") -> SlowFunctions:
    """Functions of z = (W, Theta) at fixed lam, or of z = (W, Theta, lam) when lam is None."""
    key = (model, lam, alpha, mu, rho, amplitude)
    if key in _CACHE:
        return _CACHE[key]
    free_lam = lam is None
    z = ca.SX.sym("z", 3 if free_lam else 2)
    lam_expr = z[2] if free_lam else lam
    p = ca.vertcat(lam_expr, alpha, mu, rho)
    ex = _expressions(model, z[0], z[1], p, amplitude)
    # common subexpressions merged (ca.cse): the same operations, bit for bit, ~40 % fewer of them
    fns = {name: ca.Function(name + "_fn", [z], [ca.cse(e)]) for name, e in ex.items()}
    out = SlowFunctions(
        model,
        ("W", "theta", "lam") if free_lam else ("W", "theta"),
        fns,
        {"lam": lam, "alpha": alpha, "mu": mu, "rho": rho, "amplitude": amplitude},
    )
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[key] = out
    return out


FREE_Z_NAMES = ("W", "theta", "lam", "alpha", "mu", "rho")


def free_slow_functions(model: str, *, amplitude="paper") -> SlowFunctions:
    """The same functions of z = (W, Theta, lam, alpha, mu, rho): every top parameter free, for continuation in any
    of them (`tippe_bif.analysis.parameter_space`)."""
    key = (model, "free", amplitude)
    if key not in _CACHE:
        z = ca.SX.sym("z", len(FREE_Z_NAMES))
        ex = _expressions(model, z[0], z[1], z[2:], amplitude)
        fns = {name: ca.Function(name + "_free", [z], [ca.cse(e)]) for name, e in ex.items()}
        _CACHE[key] = SlowFunctions(model, FREE_Z_NAMES, fns, {"amplitude": amplitude})
    return _CACHE[key]
