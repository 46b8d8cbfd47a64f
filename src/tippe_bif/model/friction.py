"""The friction laws at the contact, each written once as a function of the contact kinematics.

A law maps the sliding velocity of the contact point (a horizontal 2-vector), the angular velocity
about the vertical and the patch radius to the friction force and the pivot torque *per unit normal
force*.  Everything else -- the full equations of motion, the Newton-Euler oracle, the averaged
fields, the figures -- calls these functions, so adding a fourth law means adding one entry here.

Units are the seed's dimensionless ones: velocities in R*sqrt(mga/A), angular velocities in
sqrt(mga/A), lengths in R.  The body then feels the force (eps/alpha) * N * traction and the
torque (eps/alpha) * N * pivot about the vertical, where N is the normal force in units of mg
(the 1/alpha comes from the seed's scaling of eps).

Dry friction is not defined at zero slip.  The full motion treats it exactly, as slip and stick phases
(`tippe_bif.analysis.stick_slip`, with COULOMB_SLIP below as the slip phase's law); everywhere else, and in the
full motion when a delta is given, we regularise |v| by sqrt(|v|^2 + delta^2), with delta
the `slip_regularisation` (default 1e-6, in velocity units).  With delta > 0 the force is smooth and
vanishes at zero slip, so exact rolling is a steady motion; a slipping top feels the Coulomb force
to a relative error delta^2/(2|v|^2).  The averaged theory uses delta = 0, which makes every
first-order rate NaN on the set U = 0 where the law is not differentiable.  Contensou-Zhuravlev
friction uses the same regularised norm for |v| and for |omega_vertical|.

"contensou" is the seed's Pade approximation of the Coulomb-Contensou law of a Hertz contact disc;
"contensou_exact" is that law itself (closed forms in `tippe_bif.model.contact_disc`).  The exact law is smooth
except at v = omega = 0 (where it jumps like Coulomb's law) and on the rim s = |v|/(sigma |omega|) = 1, where it is
C^2 but not C^3 -- enough for the first-order averaging, which needs second derivatives.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tippe_bif.model.contact_disc import disc_law_coefficients
from tippe_bif.model.parameters import ParameterError, check_parameter, takes_top

# The Pade constants of the Contensou-Zhuravlev law for a Hertzian pressure distribution in a circular patch.
CONTENSOU_FORCE_SPIN_WEIGHT = 8.0 / (3.0 * ca.pi)  # |v| + (8/3pi) rho |w|
CONTENSOU_TORQUE_SLIP_WEIGHT = 5.0  # 5|v| + (16/3pi) rho |w|
CONTENSOU_TORQUE_SPIN_WEIGHT = 16.0 / (3.0 * ca.pi)

DEFAULT_SLIP_REGULARISATION = 1e-6


def smooth_norm(components, delta):
    """sqrt(sum x_i^2 + delta^2): the Euclidean norm, regularised at 0 when delta > 0."""
    sq = delta**2
    for x in components:
        sq = sq + x * x
    return ca.sqrt(sq)


TractionFn = Callable[..., tuple]


@dataclass(frozen=True)
class FrictionLaw:
    """One contact law.

    traction(slip_x, slip_y, spin, rho, delta) -> (force_x, force_y, pivot_torque), per unit normal
    force, in any horizontal orthonormal basis (all laws here are isotropic).
    """

    name: str
    title: str
    traction: TractionFn
    has_pivot_torque: bool  # False: Jellett's integral survives (the contact force acts at P only)
    not_differentiable_at: frozenset = frozenset()  # subset of {"slip", "spin"}: where the law has a kink
    discontinuous_at: frozenset = frozenset()  # where the force itself jumps (dry friction at zero slip)

    @property
    def smooth_at_zero_slip(self) -> bool:
        return "slip" not in self.not_differentiable_at

    def __call__(self, slip_x, slip_y, spin, rho, delta=DEFAULT_SLIP_REGULARISATION):
        return self.traction(slip_x, slip_y, spin, rho, delta)


def _viscous(slip_x, slip_y, spin, rho, delta):
    return -slip_x, -slip_y, 0 * spin


def _dry(slip_x, slip_y, spin, rho, delta):
    speed = smooth_norm((slip_x, slip_y), delta)
    return -slip_x / speed, -slip_y / speed, 0 * spin


def _contensou(slip_x, slip_y, spin, rho, delta):
    speed = smooth_norm((slip_x, slip_y), delta)
    spin_abs = smooth_norm((spin,), delta)
    force_factor = 1.0 / (speed + CONTENSOU_FORCE_SPIN_WEIGHT * rho * spin_abs)
    torque_factor = rho**2 / (CONTENSOU_TORQUE_SLIP_WEIGHT * speed + CONTENSOU_TORQUE_SPIN_WEIGHT * rho * spin_abs)
    return -force_factor * slip_x, -force_factor * slip_y, -torque_factor * spin


def _contensou_exact(slip_x, slip_y, spin, rho, delta):
    # the regularised norms of the Pade law: |v| -> sqrt(|v|^2 + delta^2), |w| -> sqrt(w^2 + delta^2)
    force_factor, torque_factor = disc_law_coefficients(slip_x**2 + slip_y**2 + delta**2, spin**2 + delta**2, rho)
    return -force_factor * slip_x, -force_factor * slip_y, -torque_factor * spin


def _coulomb_slip(slip_x, slip_y, spin, rho, floor):
    # exact Coulomb (unit traction against the slip) wherever |v| >= floor; below it the force is saturated to
    # -v/floor, only so that an integrator that steps past the stick event stays finite (see COULOMB_SLIP)
    speed = ca.sqrt(ca.fmax(slip_x * slip_x + slip_y * slip_y, floor * floor))
    return -slip_x / speed, -slip_y / speed, 0 * spin


# The slip phase of the exact (set-valued) dry law, for `tippe_bif.analysis.stick_slip`: f = -v/|v| exactly while
# |v| >= floor (the `delta` argument is the floor there, not a regularisation).  The stick-slip integrator ends the
# slip phase when |v| reaches the floor, so the saturated branch below it never enters a result.  Not a model name.
COULOMB_SLIP = FrictionLaw(
    "dry_slip",
    "dry (Coulomb), slip phase",
    _coulomb_slip,
    has_pivot_torque=False,
    not_differentiable_at=frozenset({"slip"}),
    discontinuous_at=frozenset({"slip"}),
)


FRICTION_LAWS: dict[str, FrictionLaw] = {
    "viscous": FrictionLaw("viscous", "viscous", _viscous, has_pivot_torque=False),
    "dry": FrictionLaw(
        "dry",
        "dry (Coulomb)",
        _dry,
        has_pivot_torque=False,
        not_differentiable_at=frozenset({"slip"}),
        discontinuous_at=frozenset({"slip"}),
    ),
    "contensou": FrictionLaw(
        "contensou",
        "Contensou-Zhuravlev",
        _contensou,
        has_pivot_torque=True,
        not_differentiable_at=frozenset({"slip", "spin"}),
    ),
    # smooth in slip and spin separately; only where both vanish is it undefined (as Coulomb's law at rest)
    "contensou_exact": FrictionLaw(
        "contensou_exact",
        "Contensou (exact, Hertz disc)",
        _contensou_exact,
        has_pivot_torque=True,
        discontinuous_at=frozenset({"slip_and_spin"}),
    ),
}

MODEL_NAMES = tuple(FRICTION_LAWS)


def get_friction_law(model: str | FrictionLaw) -> FrictionLaw:
    """The law for a model name; a clear error naming the allowed names otherwise."""
    if isinstance(model, FrictionLaw):
        return model
    try:
        return FRICTION_LAWS[model]
    except (KeyError, TypeError):
        allowed = ", ".join(repr(n) for n in FRICTION_LAWS)
        raise ParameterError(f"law must be one of {allowed}; got {model!r}", "law") from None


_RESULTANT_FUNCTIONS: dict[str, ca.Function] = {}


@takes_top
def contact_resultants(model: str | FrictionLaw, v, w, *, rho: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, M): the sizes of the friction force and of the pivot torque per unit eps N, for every law.

    v >= 0 is the slip speed of the contact point, w the spin about the normal (lengths in R); F opposes the slip
    and M the spin.  Pade law ("contensou"): F = v / (v + (8/3pi) rho |w|), M = rho^2 |w| / (5 v + (16/3pi) rho |w|);
    exact law ("contensou_exact"): F = f(s), M = rho m(s) with s = v / (rho |w|).  Evaluated without regularisation
    (delta = 0), so dry friction and the exact law are NaN at v = w = 0 where they are undefined.
    """
    law = get_friction_law(model)
    rho_value = check_parameter("rho", rho)
    v_arr, w_arr = np.broadcast_arrays(np.asarray(v, dtype=float), np.asarray(w, dtype=float))
    if np.any(~(v_arr >= 0)) or not np.all(np.isfinite(w_arr)):
        raise ValueError("v must be a slip speed >= 0 and w a finite spin")
    if law.name not in _RESULTANT_FUNCTIONS:
        sv, sw, sr = ca.SX.sym("v"), ca.SX.sym("w"), ca.SX.sym("rho")
        fx, _fy, pivot = law(sv, 0 * sv, sw, sr, 0.0)
        _RESULTANT_FUNCTIONS[law.name] = ca.Function(f"resultants_{law.name}", [sv, sw, sr], [-fx, pivot])
    n = max(v_arr.size, 1)
    with np.errstate(all="ignore"):
        force, pivot = _RESULTANT_FUNCTIONS[law.name].map(n)(v_arr.reshape(1, -1), w_arr.reshape(1, -1), rho_value)
    force_arr = np.array(force).reshape(v_arr.shape)
    pivot_arr = np.array(pivot).reshape(v_arr.shape)
    torque = np.where(w_arr != 0, -np.sign(w_arr) * pivot_arr, np.abs(pivot_arr))
    return force_arr, torque
