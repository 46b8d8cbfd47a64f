"""A top in SI units: its dimensionless groups, its time unit, and conversions of spin and time.

The seed's scaling (and this package's) measures time in T = sqrt(A / (m g a)), angular velocities in 1/T,
velocities in R/T, lengths in R and forces in m g.  The groups are

    alpha = a / R,    mu = m R^2 / A,    lam = C / A,    rho = sigma / R,

with A, C the transverse and axial principal moments of inertia about the CENTRE OF MASS (the seed's
convention).  Moments measured about the sphere's geometric centre O convert by the parallel-axis theorem
along the symmetry axis: A_G = A_O - m a^2, C_G = C_O (`moments_about_centre_of_mass`).

The friction constant eps.  The centre of mass obeys m dv_G/dt = f.  With v = (R/T) V, t = T tau and
f = m g F: m (R/T^2) dV/dtau = m g F, and g T^2 / R = A / (m a R) = 1 / (mu alpha), so dV/dtau = F / (mu alpha).
The package's equations read mu dV/dtau = -(eps/alpha) N traction (traction from model/friction.py, per unit
normal force; N = n / (m g)), i.e. the SI force is f = -eps n traction.  Hence

* Coulomb-type laws (dry, Contensou-Zhuravlev), f = -k n v_P/|v_P| (...): traction is v_P/|v_P| (...), so
  eps = k, the friction coefficient itself;
* the seed's viscous law f = -e n v_P, e in s/m (force per unit normal force and unit slip speed): with
  v_P = (R/T) V_P the traction is V_P, so eps = e R / T = e R sqrt(m g a / A), the slip-speed unit R/T over the
  speed 1/e at which viscous friction would equal the normal force.

The pivot torque of the Contensou laws scales the same way (torque unit m g a, patch radius rho = sigma/R), so
no other constant appears.  tests/test_physical.py integrates the SI equations of the centre of mass in
seconds and compares with the dimensionless ones.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import PARAMETER_RANGES, ParameterError, TopParameters, describe_range, small_eps_note

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
STANDARD_GRAVITY = 9.80665


# Plausibility bands of a real top, wide enough for any toy (a solid ball has A = 0.4 m R^2 about its centre, a
# thin shell 0.67; a heavy core, a stem or a hollow shell move it, but not by orders of magnitude): a value outside
# is almost surely a unit slip (g cm^2 for kg m^2, mm for m), reported rather than turned into a strange top.
A_OVER_MR2 = (0.05, 2.0)  # A (about the centre of mass) / (m R^2)
FRICTION_COEFFICIENT_MAX = 2.0  # Coulomb coefficient k in (0, 2]: rubber on glass is ~1, most pairs 0.1-0.8


def _positive(name: str, value: float, unit: str) -> float:
    if isinstance(value, (str, bytes, bool)):  # as in study files: numbers are not parsed from text
        raise ParameterError(f"{name} must be a positive number ({unit}); got {value!r}", name)
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a positive number ({unit}); got {value!r}", name) from None
    if not (math.isfinite(x) and x > 0):
        raise ParameterError(f"{name} = {value!r} must be positive and finite ({unit}), i.e. in (0, inf)", name)
    return x


def _under_key(exc: ParameterError, keys: dict[str, str]) -> ParameterError:
    """The same error under the key the caller of `from_physical` wrote: its inputs reach the helpers by other
    names (A as A_centre, the weight m g as load)."""
    return ParameterError(exc.message, keys.get(exc.key or "", exc.key))


def moments_about_centre_of_mass(A_centre: float, C_centre: float, *, mass: float, com_offset: float):
    """(A, C) about the centre of mass from the moments about the sphere's centre (parallel axes, offset a along
    the symmetry axis): A = A_centre - m a^2, C = C_centre.  Raises ParameterError if A would not be positive."""
    A_c = _positive("A_centre", A_centre, "kg m^2")
    C_c = _positive("C_centre", C_centre, "kg m^2")
    m = _positive("mass", mass, "kg")
    a = _positive("com_offset", com_offset, "m")
    A = A_c - m * a * a
    if A <= 0:
        raise ParameterError(
            f"A_centre = {A_c:g} kg m^2 must exceed m a^2 = {m * a * a:g} kg m^2 (the transverse moment about the "
            "centre of mass, A_centre - m a^2, must be positive)",
            "A_centre",
        )
    return A, C_c


@dataclass(frozen=True)
class PhysicalTop:
    """A real top: SI inputs and the dimensionless quantities the package works with.

    Inputs (SI): radius R [m], com_offset a [m] (centre of mass below the sphere's centre when upright),
    mass m [kg], A, C [kg m^2] principal moments about the centre of mass, friction_coefficient k [-] (dry and
    Contensou laws), viscous_coefficient e [s/m] (viscous law f = -e n v_P), contact_radius sigma [m]
    (Contensou laws), g [m/s^2].

    Derived: alpha, mu, lam, rho (rho = 0 without a contact radius), time_unit T [s], eps_for(model).

    Validated when built (directly or by `from_physical`, the study files' ``top.physical`` too): positive finite
    numbers (not text, not booleans), a < R, sigma < R, friction_coefficient in (0, 2], A / (m R^2) in
    [0.05, 2] (`A_OVER_MR2`), and dimensionless groups in TopParameters' ranges.  ParameterError (a ValueError)
    otherwise, its message starting with the quantity's name and its ``key`` the input to change ("C" for C/A
    out of range, "A" for m R^2/A).
    """

    radius: float
    com_offset: float
    mass: float
    A: float
    C: float
    friction_coefficient: float | None = None
    viscous_coefficient: float | None = None
    contact_radius: float | None = None
    g: float = 9.81

    def __post_init__(self) -> None:
        units = {"radius": "m", "com_offset": "m", "mass": "kg", "A": "kg m^2", "C": "kg m^2", "g": "m/s^2"}
        for name, unit in units.items():
            object.__setattr__(self, name, _positive(name, getattr(self, name), unit))
        optional = {"friction_coefficient": "-", "viscous_coefficient": "s/m", "contact_radius": "m"}
        for name, unit in optional.items():
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _positive(name, getattr(self, name), unit))
        R, a, m = self.radius, self.com_offset, self.mass
        if a >= R:
            raise ParameterError(
                f"com_offset = {a:g} m must be smaller than radius = {R:g} m (a/R in (0, 1))", "com_offset"
            )
        if self.contact_radius is not None and self.contact_radius >= R:
            raise ParameterError(
                f"contact_radius = {self.contact_radius:g} m must be smaller than radius = {R:g} m (sigma/R in [0, 1))",
                "contact_radius",
            )
        k = self.friction_coefficient
        if k is not None and k > FRICTION_COEFFICIENT_MAX:
            raise ParameterError(
                f"friction_coefficient = {k:g} is implausible for a top: allowed (0, {FRICTION_COEFFICIENT_MAX:g}] "
                "(the Coulomb coefficient; rubber on glass is about 1)",
                "friction_coefficient",
            )
        lo, hi = A_OVER_MR2
        ratio = self.A / (m * R * R)
        if not lo <= ratio <= hi:
            raise ParameterError(
                f"A = {self.A:g} kg m^2 is implausible for a {m:g} kg top of radius {R:g} m: A/(m R^2) = {ratio:.3g}, "
                f"allowed [{lo:g}, {hi:g}] (a solid ball has 0.4; check the unit, kg m^2)",
                "A",
            )
        _dimensionless_in_range("lam", self.lam, f"C/A = {self.C:g}/{self.A:g}", "C")
        _dimensionless_in_range("mu", self.mu, "m R^2/A", "A")

    # ----- dimensionless groups
    @property
    def alpha(self) -> float:
        return self.com_offset / self.radius

    @property
    def mu(self) -> float:
        return self.mass * self.radius**2 / self.A

    @property
    def lam(self) -> float:
        return self.C / self.A

    @property
    def rho(self) -> float:
        return 0.0 if self.contact_radius is None else self.contact_radius / self.radius

    @property
    def time_unit(self) -> float:
        """T = sqrt(A / (m g a)) in seconds: dimensionless time tau = t / T."""
        return math.sqrt(self.A / (self.mass * self.g * self.com_offset))

    @property
    def velocity_unit(self) -> float:
        """R / T in m/s."""
        return self.radius / self.time_unit

    @property
    def eps_coulomb(self) -> float | None:
        """eps of the dry and Contensou laws: the friction coefficient (None if not given)."""
        return self.friction_coefficient

    @property
    def eps_viscous(self) -> float | None:
        """eps of the viscous law: e R / T (None if no viscous coefficient was given)."""
        return None if self.viscous_coefficient is None else self.viscous_coefficient * self.velocity_unit

    @property
    def eps(self) -> float | None:
        """The Coulomb eps if a friction coefficient was given, else the viscous one (use `eps_for` per law)."""
        return self.eps_coulomb if self.eps_coulomb is not None else self.eps_viscous

    def eps_for(self, model: str) -> float:
        """eps of the friction law `model`; ParameterError naming (and keyed by) the missing coefficient if it was
        not given."""
        law = get_friction_law(model)
        if law.name == "viscous":
            if self.eps_viscous is None:
                raise ParameterError(
                    "viscous_coefficient is needed for the viscous law (s/m, in (0, inf))", "viscous_coefficient"
                )
            return self.eps_viscous
        if self.eps_coulomb is None:
            raise ParameterError(
                f"friction_coefficient is needed for the {law.name} law (dimensionless, in (0, inf))",
                "friction_coefficient",
            )
        if law.has_pivot_torque and self.contact_radius is None:
            raise ParameterError(
                f"contact_radius is needed for the {law.name} law (m, in (0, radius))", "contact_radius"
            )
        return self.eps_coulomb

    def parameters(self, model: str | None = None) -> TopParameters:
        """The validated dimensionless TopParameters (eps of `model`, or `eps` when no model is named), e.g. for
        ``top=``.  ParameterError if the top has no friction coefficient to give eps (none is invented)."""
        eps = self.eps_for(model) if model is not None else self.eps
        if eps is None:
            raise ParameterError(
                "eps: this top has neither friction_coefficient nor viscous_coefficient, so it has no friction "
                "constant; give one to from_physical",
                "friction_coefficient",
            )
        return TopParameters(self.lam, self.alpha, self.mu, self.rho, eps)

    # ----- conversions
    def spin_rad_s(self, n: float) -> float:
        """A dimensionless angular velocity in rad/s."""
        return float(n) / self.time_unit

    def spin_rpm(self, n: float) -> float:
        """A dimensionless angular velocity in revolutions per minute."""
        return self.spin_rad_s(n) * RPM_PER_RAD_S

    def spin_dimensionless(self, *, rad_s: float | None = None, rpm: float | None = None) -> float:
        """rad/s or rpm (exactly one) to the package's dimensionless spin."""
        if (rad_s is None) == (rpm is None):
            raise ParameterError("give exactly one of rad_s and rpm", "rad_s")
        omega = float(rad_s) if rad_s is not None else float(rpm) / RPM_PER_RAD_S  # type: ignore[arg-type]
        return omega * self.time_unit

    def seconds(self, tau: float) -> float:
        """Dimensionless time tau in seconds."""
        return float(tau) * self.time_unit

    def tau(self, seconds: float) -> float:
        """Seconds in dimensionless time."""
        return float(seconds) / self.time_unit

    def as_dict(self) -> dict[str, float | None]:
        """Both forms, JSON-ready: the SI inputs and the dimensionless groups."""
        return {
            "radius_m": self.radius,
            "com_offset_m": self.com_offset,
            "mass_kg": self.mass,
            "A_kg_m2": self.A,
            "C_kg_m2": self.C,
            "friction_coefficient": self.friction_coefficient,
            "viscous_coefficient_s_per_m": self.viscous_coefficient,
            "contact_radius_m": self.contact_radius,
            "g_m_s2": self.g,
            "alpha": self.alpha,
            "mu": self.mu,
            "lam": self.lam,
            "rho": self.rho,
            "eps_coulomb": self.eps_coulomb,
            "eps_viscous": self.eps_viscous,
            "time_unit_s": self.time_unit,
        }


# ----------------------------------------------------------------------------------------------------------
# The contact disc from the materials (Hertz)
# ----------------------------------------------------------------------------------------------------------
def effective_modulus(
    youngs_modulus: float, poisson_ratio: float, table_youngs_modulus: float, table_poisson_ratio: float
) -> float:
    """E* in Pa of two elastic bodies in contact: 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2 (Hertz; Johnson, ch. 4)."""
    e1 = _positive("youngs_modulus", youngs_modulus, "Pa")
    e2 = _positive("table_youngs_modulus", table_youngs_modulus, "Pa")
    for name, nu in (("poisson_ratio", poisson_ratio), ("table_poisson_ratio", table_poisson_ratio)):
        if not (isinstance(nu, (int, float)) and -1.0 < float(nu) < 0.5 + 1e-12):
            raise ParameterError(f"{name} = {nu!r} must be a Poisson ratio in (-1, 0.5]", name)
    return 1.0 / ((1.0 - float(poisson_ratio) ** 2) / e1 + (1.0 - float(table_poisson_ratio) ** 2) / e2)


def hertz_contact_radius(*, radius: float, load: float, modulus: float) -> float:
    """Radius a in m of the Hertz contact of a sphere (radius R) pressed on a flat by `load` F (N):

        a = (3 F R / (4 E*))^(1/3),   E* = `modulus` (`effective_modulus`), the pressure p0 sqrt(1 - r^2/a^2),
        p0 = 3 F / (2 pi a^2), the approach d = a^2 / R.

    For a top standing on its ball the load is its weight m g.  tests/test_physical.py checks it against the
    Boussinesq displacement of that pressure computed by quadrature (it must match the sphere's gap d - r^2/(2R)).
    """
    R = _positive("radius", radius, "m")
    F = _positive("load", load, "N")
    E = _positive("effective_modulus", modulus, "Pa")
    return (3.0 * F * R / (4.0 * E)) ** (1.0 / 3.0)


def _contact_radius_from_materials(
    *, radius, mass, g, youngs_modulus, poisson_ratio, table_youngs_modulus, table_poisson_ratio, modulus
) -> float | None:
    """from_physical's contact radius when none is given: Hertz, from E* or from both bodies' materials."""
    materials = (youngs_modulus, poisson_ratio, table_youngs_modulus, table_poisson_ratio)
    if modulus is None and all(m is None for m in materials):
        return None
    if modulus is not None and any(m is not None for m in materials):
        raise ParameterError(
            "effective_modulus: give either effective_modulus or the four material constants, not both",
            "effective_modulus",
        )
    if modulus is None:
        missing = [n for n, m in zip(_MATERIAL_KEYS, materials) if m is None]
        if missing:
            raise ParameterError(
                f"{missing[0]} is needed with the other material constants ({', '.join(_MATERIAL_KEYS)}) for the "
                "Hertz contact radius",
                missing[0],
            )
        modulus = effective_modulus(*materials)
    try:
        return hertz_contact_radius(radius=radius, load=mass * g, modulus=modulus)
    except ParameterError as exc:
        raise _under_key(exc, {"load": "mass"}) from None


_MATERIAL_KEYS = ("youngs_modulus", "poisson_ratio", "table_youngs_modulus", "table_poisson_ratio")


def _dimensionless_in_range(name: str, value: float, what: str, key: str) -> None:
    """A derived group in its range; the error is keyed by the SI input `key` that sets it."""
    lo, lo_in, hi, hi_in, meaning = PARAMETER_RANGES[name]
    ok = (value >= lo if lo_in else value > lo) and (value <= hi if hi_in else value < hi)
    if not ok:
        raise ParameterError(
            f"{what} gives {name} = {value:.6g}, outside the allowed range {describe_range(name)} ({meaning})", key
        )


def from_physical(
    *,
    radius: float,
    com_offset: float,
    mass: float,
    A: float,
    C: float,
    friction_coefficient: float | None = None,
    viscous_coefficient: float | None = None,
    contact_radius: float | None = None,
    g: float = 9.81,
    moments_about: Literal["centre_of_mass", "sphere_centre"] = "centre_of_mass",
    youngs_modulus: float | None = None,
    poisson_ratio: float | None = None,
    table_youngs_modulus: float | None = None,
    table_poisson_ratio: float | None = None,
    effective_modulus: float | None = None,
) -> PhysicalTop:
    """A top from SI quantities (see `PhysicalTop`, which validates them); ParameterError (a ValueError) naming the
    quantity and its range otherwise, its ``key`` the keyword of this call to change.

    A and C are the principal moments about the centre of mass (the seed's convention); with
    moments_about="sphere_centre" they are taken about the sphere's centre and converted (A - m a^2, C).

    Without contact_radius, the Contensou laws' contact disc can come from the materials: the Hertz radius
    a = (3 m g R / (4 E*))^(1/3) (`hertz_contact_radius`) with E* = effective_modulus [Pa], or from the top's and the
    table's youngs_modulus [Pa] and poisson_ratio (1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2).
    """
    R = _positive("radius", radius, "m")
    a = _positive("com_offset", com_offset, "m")
    m = _positive("mass", mass, "kg")
    g_ = _positive("g", g, "m/s^2")
    if moments_about == "sphere_centre":
        try:
            A_, C_ = moments_about_centre_of_mass(A, C, mass=m, com_offset=a)
        except ParameterError as exc:
            raise _under_key(exc, {"A_centre": "A", "C_centre": "C"}) from None
    elif moments_about == "centre_of_mass":
        A_, C_ = _positive("A", A, "kg m^2"), _positive("C", C, "kg m^2")
    else:
        raise ParameterError(
            f"moments_about must be 'centre_of_mass' or 'sphere_centre'; got {moments_about!r}", "moments_about"
        )
    if contact_radius is None:
        contact_radius = _contact_radius_from_materials(
            radius=R,
            mass=m,
            g=g_,
            youngs_modulus=youngs_modulus,
            poisson_ratio=poisson_ratio,
            table_youngs_modulus=table_youngs_modulus,
            table_poisson_ratio=table_poisson_ratio,
            modulus=effective_modulus,
        )
    elif effective_modulus is not None or youngs_modulus is not None:
        raise ParameterError(
            "contact_radius: give either contact_radius or the materials (Hertz), not both", "contact_radius"
        )
    top = PhysicalTop(R, a, m, A_, C_, friction_coefficient, viscous_coefficient, contact_radius, g_)  # validates
    regime = small_eps_note({"Coulomb-type laws": top.eps_coulomb, "viscous": top.eps_viscous})
    if regime:
        warnings.warn(regime, UserWarning, stacklevel=2)  # shown once per calling line (Python's default filter)
    return top
