"""A top in SI units: the dimensionless groups, eps of each law and the time unit, checked against SI physics.

The checks go through the package's own dimensionless equations of motion and ask them questions whose
answers are known in SI from first principles:
* the centre of mass of a top that slides without rolling decelerates as the SI law says: -e g v (viscous,
  f = -e n v_P with n = m g) and -k g (Coulomb, f = -k n v_P/|v_P|), converted with R/T^2;
* the frictionless top rocks about upright with period 2 pi sqrt(A / (m g a)) seconds (small tilt, no spin:
  the centre of mass moves only vertically, to second order, so the rocking is a pendulum of moment A);
* the parallel-axis conversion against a solid body whose moments are known about both points.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tippe_bif as tb
from tippe_bif.model.equations import full_model

# the example top has the real eps = k = 0.3, which from_physical flags (tested below); not noise for every test
pytestmark = pytest.mark.filterwarnings("ignore:.*small-eps regime:UserWarning")

DESK_TOP = dict(radius=0.015, com_offset=0.003, mass=0.015, A=1.5e-6, C=1.35e-6)


def _rhs(model, top: tb.PhysicalTop, x):
    params = top.parameters(model)
    return np.array(full_model(model).rhs(x, params.vector(), 1e-9)).ravel()


@pytest.mark.parametrize("model", ["viscous", "dry"])
def test_centre_of_mass_decelerates_as_the_si_law_says(model):
    top = tb.from_physical(**DESK_TOP, friction_coefficient=0.3, viscous_coefficient=2.0)
    v0 = 0.05  # m/s, sliding along X; no rotation, tiny tilt so that the Euler angles are regular
    V0 = v0 / top.velocity_unit
    x = [V0, 0.0, 0.0, 0.0, 0.0, 1e-7, 0.0, 0.0]
    dV = _rhs(model, top, x)[0]
    accel_si = dV * top.radius / top.time_unit**2  # dv/dt = (R/T^2) dV/dtau
    n_over_m = top.g  # the top is upright and at rest in rotation: n = m g
    expected = -top.viscous_coefficient * n_over_m * v0 if model == "viscous" else -top.friction_coefficient * top.g
    assert accel_si == pytest.approx(expected, rel=1e-6)


def test_frictionless_rocking_period_is_the_time_unit():
    top = tb.from_physical(**DESK_TOP, friction_coefficient=0.3)
    params = top.parameters("dry").with_(eps=0.0)
    fn = full_model("dry").rhs

    def f(_t, x):
        return np.array(fn(x, params.vector(), 1e-9)).ravel()

    # Small tilt, no rotation: theta swings through upright; a quarter of the rocking period is the first
    # time theta reaches 0 (the Euler-angle equations are regular there when no precession rate is present).
    theta0 = 1e-3
    x0 = [0.0, 0.0, 0.0, 0.0, 0.0, theta0, 0.0, 0.0]
    sol = solve_ivp(f, (0, 3.0), x0, rtol=1e-11, atol=1e-16, dense_output=True, max_step=0.01)
    t = np.linspace(0, 3.0, 30001)
    th = sol.sol(t)[5]
    k = int(np.argmax(th <= 0))
    assert k > 0, "theta never reached upright"
    quarter = t[k - 1] + (t[k] - t[k - 1]) * th[k - 1] / (th[k - 1] - th[k])
    period_s = 4 * quarter * top.time_unit
    assert period_s == pytest.approx(2 * math.pi * math.sqrt(DESK_TOP["A"] / (0.015 * 9.81 * 0.003)), rel=2e-3)


def test_groups_and_eps_of_each_law():
    top = tb.from_physical(
        **DESK_TOP, friction_coefficient=0.3, viscous_coefficient=2.0, contact_radius=0.00105, g=9.81
    )
    assert top.alpha == pytest.approx(0.2)
    assert top.mu == pytest.approx(0.015 * 0.015**2 / 1.5e-6)
    assert top.lam == pytest.approx(0.9)
    assert top.rho == pytest.approx(0.07)
    T = math.sqrt(1.5e-6 / (0.015 * 9.81 * 0.003))
    assert top.time_unit == pytest.approx(T)
    assert top.eps_for("dry") == top.eps_for("contensou") == 0.3
    assert top.eps_for("viscous") == pytest.approx(2.0 * 0.015 / T)
    p = top.parameters("viscous")
    assert (p.lam, p.alpha, p.rho) == pytest.approx((0.9, 0.2, 0.07))


def test_conversions_round_trip():
    top = tb.from_physical(**DESK_TOP, friction_coefficient=0.3)
    n = 12.5
    assert top.spin_rad_s(n) == pytest.approx(n / top.time_unit)
    assert top.spin_rpm(n) == pytest.approx(top.spin_rad_s(n) * 60 / (2 * math.pi))
    assert top.spin_dimensionless(rpm=top.spin_rpm(n)) == pytest.approx(n)
    assert top.spin_dimensionless(rad_s=top.spin_rad_s(n)) == pytest.approx(n)
    assert top.tau(top.seconds(37.0)) == pytest.approx(37.0)
    with pytest.raises(ValueError, match="exactly one"):
        top.spin_dimensionless(rad_s=1.0, rpm=1.0)


def test_parallel_axis_conversion_matches_a_solid_sphere_with_a_point_mass():
    # A uniform sphere (mass M, radius R) plus a point mass q on the symmetry axis at depth d below the centre.
    M, q, R, d = 0.012, 0.003, 0.015, 0.012
    m = M + q
    a = q * d / m  # centre of mass below the centre
    A_centre = 0.4 * M * R**2 + q * d**2
    C_centre = 0.4 * M * R**2
    A_com = 0.4 * M * R**2 + M * a**2 + q * (d - a) ** 2  # computed about G directly
    top = tb.from_physical(
        radius=R, com_offset=a, mass=m, A=A_centre, C=C_centre, friction_coefficient=0.3, moments_about="sphere_centre"
    )
    assert top.A == pytest.approx(A_com, rel=1e-12)
    assert top.C == pytest.approx(C_centre, rel=1e-12)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"radius": -0.01}, r"radius = -0.01 must be positive"),
        ({"mass": 0}, r"mass = 0 must be positive"),
        ({"com_offset": 0.02}, r"com_offset = 0.02 m must be smaller than radius"),
        ({"C": 4e-6}, r"lam = 2.66667, outside the allowed range \(0, 2\]"),
        ({"contact_radius": 0.02}, r"contact_radius = 0.02 m must be smaller than radius"),
        ({"friction_coefficient": -0.1}, r"friction_coefficient = -0.1 must be positive"),
        ({"A": float("nan")}, r"A = nan must be positive and finite"),
    ],
)
def test_bad_values_name_the_quantity_and_range(changes, match):
    kwargs = dict(DESK_TOP, friction_coefficient=0.3) | changes
    with pytest.raises(ValueError, match=match):
        tb.from_physical(**kwargs)


def test_missing_coefficient_is_named_for_the_law():
    top = tb.from_physical(**DESK_TOP, friction_coefficient=0.3)
    with pytest.raises(ValueError, match="viscous_coefficient is needed"):
        top.eps_for("viscous")
    with pytest.raises(ValueError, match="contact_radius is needed"):
        top.eps_for("contensou")


# ---- the study file's top.physical ----------------------------------------------------------

PHYS = (
    "name: phys\n"
    "top:\n"
    "  physical: {radius: 0.015, com_offset: 0.003, mass: 0.015, A: 1.5e-6, C: 1.35e-6, "
    "friction_coefficient: 0.3, contact_radius: 0.00105}\n"
    "models: [dry, contensou]\n"
)


def test_study_with_a_physical_top_gets_its_groups_and_lambda():
    from tippe_bif.study import load_study_text

    study = load_study_text(PHYS, "s.yaml")
    assert study.lambdas == [pytest.approx(0.9)]
    assert (study.top.alpha, study.top.rho) == pytest.approx((0.2, 0.07))
    assert study.top.eps_for("dry") == 0.3
    dumped = study.normalised()["top"]
    assert dumped["physical"]["radius"] == 0.015 and dumped["alpha"] == pytest.approx(0.2)  # both forms


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("top:\n", "top:\n  alpha: 0.2\n"), "top.alpha: give either top.physical"),
        (lambda t: t + "lambdas: [1.0]\n", "lambdas: is fixed by top.physical (C/A = 0.9)"),
        (lambda t: t.replace("[dry, contensou]", "[viscous]"), "top.physical.viscous_coefficient: viscous_coeff"),
        (lambda t: t.replace("com_offset: 0.003", "com_offset: 0.02"), "top.physical.com_offset: com_offset = 0.02"),
        (lambda t: t.replace("C: 1.35e-6", "C: 3.5e-6"), "top.physical.C: C/A = 3.5e-06/1.5e-06 gives lam"),
        (lambda t: t.replace("mass: 0.015", "mass: -1"), "top.physical.mass: mass = -1.0 must be positive"),
    ],
)
def test_study_physical_top_errors_name_the_key(edit, message):
    from tippe_bif.study import StudyError, load_study_text

    with pytest.raises(StudyError) as info:
        load_study_text(edit(PHYS), "s.yaml")
    assert str(info.value).startswith("s.yaml: " + message), str(info.value)


def test_exponent_without_a_dot_is_a_number_in_study_files():
    """YAML 1.1 reads 1e-6 as text; a physicist writes moments of inertia that way, so the loader reads a number."""
    from tippe_bif.study import load_study_text

    text = PHYS.replace("A: 1.5e-6, C: 1.35e-6", "A: 15e-7, C: 135e-8")
    study = load_study_text(text, "s.yaml")
    assert study.lambdas == [pytest.approx(0.9)]
    assert load_study_text("name: x\nlambdas: [9e-1]\n", "s.yaml").lambdas == [0.9]


# ----------------------------------------------------------------------------------------------------------
# Hertz contact radius from the materials
# ----------------------------------------------------------------------------------------------------------
def test_hertz_radius_makes_the_boussinesq_displacement_fit_the_sphere():
    # Independent of the formula: the surface displacement of the two half-spaces under the Hertz pressure
    # p0 sqrt(1 - r^2/a^2), total load F, computed by quadrature (Boussinesq, u(s) = 1/(pi E*) int p/dist dA, in polar
    # coordinates about the field point so the integrand is regular), must equal the gap of a sphere pressed by d:
    # u(s) = d - s^2/(2R) for every s < a.  That fixes a and d; the closed form must give the same a.
    from scipy.integrate import dblquad

    from tippe_bif.model.physical import effective_modulus, hertz_contact_radius

    R, F = 0.0125, 0.012 * 9.81
    e_star = effective_modulus(3.0e9, 0.35, 10.0e9, 0.3)  # plastic top on a hardwood table
    assert e_star == pytest.approx(1.0 / ((1 - 0.35**2) / 3.0e9 + (1 - 0.3**2) / 10.0e9), rel=1e-15)
    a = hertz_contact_radius(radius=R, load=F, modulus=e_star)
    p0 = 3 * F / (2 * np.pi * a**2)

    def displacement(s):
        def pressure(t, phi):
            x, y = s + t * np.cos(phi), t * np.sin(phi)
            return p0 * np.sqrt(max(0.0, 1 - (x * x + y * y) / a**2))

        def reach(phi):  # distance from (s, 0) to the rim along phi
            c = np.cos(phi)
            return -s * c + np.sqrt(a * a - s * s * (1 - c * c))

        value, _ = dblquad(pressure, 0.0, 2 * np.pi, 0.0, reach, epsabs=0.0, epsrel=1e-10)
        return value / (np.pi * e_star)

    offsets = np.array([0.0, 0.3, 0.7]) * a
    u = np.array([displacement(s) for s in offsets])
    approach = u + offsets**2 / (2 * R)  # constant (the rigid approach d) iff the pressure fits the sphere
    assert np.ptp(approach) < 1e-8 * approach[0]
    assert approach[0] == pytest.approx(a * a / R, rel=1e-8)


def test_from_physical_derives_the_contact_radius_from_materials():
    from tippe_bif.model.physical import from_physical

    base = dict(radius=0.0125, com_offset=0.0022, mass=0.012, A=6.8e-7, C=6.1e-7, friction_coefficient=0.3)
    top = from_physical(
        **base, youngs_modulus=3.0e9, poisson_ratio=0.35, table_youngs_modulus=10.0e9, table_poisson_ratio=0.3
    )
    same = from_physical(**base, effective_modulus=1.0 / ((1 - 0.35**2) / 3.0e9 + (1 - 0.3**2) / 10.0e9))
    assert top.contact_radius == pytest.approx(same.contact_radius, rel=1e-14)
    assert 5e-5 < top.contact_radius < 5e-4  # a tenth of a millimetre: a desk top's contact
    assert top.rho == pytest.approx(top.contact_radius / 0.0125)
    assert top.eps_for("contensou_exact") == 0.3
    assert from_physical(**base).contact_radius is None
    with pytest.raises(ValueError, match="table_poisson_ratio"):
        from_physical(**base, youngs_modulus=3.0e9, poisson_ratio=0.35, table_youngs_modulus=10.0e9)
    with pytest.raises(ValueError, match="poisson_ratio"):
        from_physical(
            **base, youngs_modulus=3.0e9, poisson_ratio=0.7, table_youngs_modulus=1e10, table_poisson_ratio=0.3
        )
    with pytest.raises(ValueError, match="not both"):
        from_physical(**base, contact_radius=3e-4, effective_modulus=2e9)


def test_a_real_friction_coefficient_is_flagged_as_outside_the_averaged_regime():
    from tippe_bif.model.parameters import small_eps_note

    base = dict(radius=0.0125, com_offset=0.0022, mass=0.012, A=6.8e-7, C=6.1e-7)
    with pytest.warns(UserWarning, match="small-eps regime.*full motion"):
        tb.from_physical(**base, friction_coefficient=0.3)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tb.from_physical(**base, friction_coefficient=0.05)  # the seed's regime: no note
    assert small_eps_note({"viscous": 0.05, "dry": 0.1}) is None
    note = small_eps_note({"viscous": 0.05, "dry": 0.3})
    assert note is not None and "dry eps = 0.3" in note and "viscous" not in note.split(":")[0]
