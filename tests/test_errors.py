"""One error type per layer, each carrying the key it is about (issue 19).

From outside: a bad input of each layer raises that layer's type, which is still the builtin it replaced (callers'
``except ValueError`` keep working); its ``key`` is the name the caller wrote; it survives pickling (errors come
back from worker processes); and for a top in SI units the key is the very key a study file's error names, so
the study layer can route errors by ``.key`` instead of parsing their text.
"""

from __future__ import annotations

import pickle

import casadi as ca
import numpy as np
import pytest

import tippe_bif as tb
from tippe_bif.study import StudyError, load_study_text

# A plausible desk top (the study top of tests/test_physical.py): every case below breaks one thing of it
DESK = {"radius": 0.015, "com_offset": 0.003, "mass": 0.015, "A": 1.5e-6, "C": 1.35e-6, "friction_coefficient": 0.3}

# (change to the desk top, the keyword the caller has to fix): written from the meaning of each input
PHYSICAL_CASES = [
    ({"mass": -1.0}, "mass"),
    ({"radius": 0.0}, "radius"),
    ({"g": float("inf")}, "g"),
    ({"A": 8.21}, "A"),  # kg m^2 for a 15 g ball: a unit slip
    ({"C": 3.5e-6}, "C"),  # C/A > 2: lam out of range, and C is the input that sets it
    ({"com_offset": 0.02}, "com_offset"),  # beyond the radius
    ({"friction_coefficient": 5.0}, "friction_coefficient"),
    ({"contact_radius": 0.02}, "contact_radius"),
    ({"moments_about": "sphere_centre", "A": 1.0e-7}, "A"),  # A about the centre below m a^2: the caller's A
    ({"youngs_modulus": 2e9}, "poisson_ratio"),  # the first missing material constant
    ({"effective_modulus": 1e9, "youngs_modulus": 2e9}, "effective_modulus"),
    ({"contact_radius": 1e-4, "effective_modulus": 1e9}, "contact_radius"),
]


def _physical_error(changes) -> tb.ParameterError:
    with pytest.raises(tb.ParameterError) as info:
        tb.from_physical(**(DESK | changes))
    return info.value


@pytest.mark.parametrize(("changes", "key"), PHYSICAL_CASES)
def test_a_physical_quantity_out_of_range_is_a_parameter_error_keyed_by_the_callers_keyword(changes, key):
    err = _physical_error(changes)
    assert isinstance(err, ValueError)
    assert err.key == key and err.message == str(err) and "\n" not in str(err)


@pytest.mark.parametrize(("changes", "key"), PHYSICAL_CASES)
def test_the_key_is_the_one_a_study_file_names(changes, key):
    err = _physical_error(changes)
    keys = ", ".join(f"{k}: {v}" for k, v in (DESK | changes).items())
    text = f"name: t\nmodels: [dry]\ncompute: [equilibria]\ntop:\n  physical: {{{keys}}}\n"
    with pytest.raises(StudyError) as info:
        load_study_text(text, "t.yaml")
    assert str(info.value).startswith(f"t.yaml: top.physical.{err.key}: ")


def test_a_missing_friction_coefficient_is_keyed_by_it():
    top = tb.from_physical(**{k: v for k, v in DESK.items() if k != "friction_coefficient"}, viscous_coefficient=0.3)
    with pytest.raises(tb.ParameterError) as info:
        top.eps_for("dry")
    assert info.value.key == "friction_coefficient"
    no_friction = tb.PhysicalTop(0.015, 0.003, 0.015, 1.5e-6, 1.35e-6)
    with pytest.raises(tb.ParameterError) as info:
        no_friction.parameters()
    assert info.value.key == "friction_coefficient"


def test_a_dimensionless_parameter_is_keyed_by_its_name():
    with pytest.raises(tb.ParameterError) as info:
        tb.TopParameters(lam=2.5)
    assert info.value.key == "lam"
    with pytest.raises(tb.ParameterError) as info:
        tb.averaged_rates("viscous", 1.0, 1.0, lam=1.1, alpha=0.3, top=tb.TopParameters(lam=1.1, alpha=0.25))
    assert info.value.key == "alpha"


def _circle() -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function("circle", [x], [x[0] ** 2 + x[1] ** 2 - 1])


def test_the_continuation_core_raises_numerics_errors_keyed_by_the_argument():
    from tippe_bif.numerics import ContinuationProblem, ContinuationSettings, NumericsError, continue_branch

    cases = [
        (lambda: ContinuationSettings(min_step=0.0), "min_step"),
        (lambda: ContinuationSettings(max_angle=2.0), "max_angle"),
        (lambda: ContinuationProblem(_circle(), scale=[1.0, -1.0]), "scale"),
        (lambda: ContinuationProblem(_circle(), bounds=([0, 0], [-1, 1])), "bounds"),
        (lambda: continue_branch(_circle(), [np.nan, 0.0]), "start"),
        (lambda: continue_branch(ContinuationProblem(_circle(), bounds=([-2, 0.5], [2, 2])), [1.0, 0.0]), "start"),
    ]
    for call, key in cases:
        with pytest.raises(NumericsError) as info:
            call()
        assert isinstance(info.value, ValueError) and info.value.key == key
    assert tb.NumericsError is NumericsError


def test_the_analysis_raises_analysis_errors_keyed_by_the_argument():
    cases = [
        (lambda: tb.locus("viscous", "LP", vary=("lam", "lam")), "vary"),
        (lambda: tb.locus("viscous", "XX", vary=("lam", "alpha")), "kind"),
        (lambda: tb.continuation("contensou", vary="alpha", L=3.0, lam=1.1), "law"),
        (lambda: tb.boundary_transitions("viscous", lam_range=(1.5, 0.6)), "lam_range"),
        (lambda: tb.outcome("viscous", lam=1.1, spin=5.0, tilt=4.0), "tilt"),
    ]
    for call, key in cases:
        with pytest.raises(tb.AnalysisError) as info:
            call()
        err = info.value
        assert isinstance(err, ValueError) and isinstance(err, RuntimeError) and err.key == key


@pytest.mark.parametrize("kind", ["ParameterError", "NumericsError", "AnalysisError"])
def test_errors_cross_processes_with_their_key(kind):
    err = getattr(tb, kind)("lam = 3 is outside the allowed range (0, 2]", "lam")
    err.add_note("raised in a worker")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is type(err) and str(back) == str(err) and back.key == "lam"
    assert back.__notes__ == ["raised in a worker"]
    assert isinstance(back, tb.KeyedError) and isinstance(back, ValueError)
