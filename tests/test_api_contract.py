"""The public API agrees with the study files: the same inputs are accepted, the same outputs produced."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tippe_bif as tb


@pytest.mark.parametrize("bad", ["1.1", b"1.1", True])
def test_numbers_are_not_parsed_from_text_in_the_api_either(bad):
    with pytest.raises(tb.ParameterError, match=r"lam must be a number in \(0, 2\]"):
        tb.averaged_rates("viscous", 1.5, 1.0, lam=bad)
    with pytest.raises(tb.ParameterError, match="alpha must be a number"):
        tb.TopParameters(1.1, alpha="0.2")


def test_stability_chart_of_a_law_with_pivot_torque_is_empty_not_an_error():
    loci, points = tb.stability_chart("contensou", lam_range=(0.8, 1.2))
    assert loci == [] and points == []
    with pytest.raises(ValueError, match="lam_range"):
        tb.stability_chart("contensou", lam_range=(1.2, 0.8))


def test_launch_state_is_a_spin_about_the_symmetry_axis_with_the_centre_of_mass_at_rest():
    # Independent check through Jellett's integral, seed l = R A omega_y sin(theta) + (R cos(theta) - a) C omega_z:
    # with omega = n e_zeta (omega_y = 0) and in the units A R sqrt(m g a / A), L = lam n (cos(tilt) - alpha).
    from tippe_bif.model.equations import full_model

    lam, alpha, n, tilt = 1.1, 0.2, 7.0, 0.3
    p = tb.TopParameters(lam, alpha=alpha)
    x = tb.launch_state(n, tilt)
    _E, _u, _upsilon, L = (float(v) for v in full_model("viscous").invariants(x, p.vector()))
    assert L == pytest.approx(lam * n * (math.cos(tilt) - alpha), rel=1e-12)
    traj = tb.simulate("viscous", x, p.with_(eps=0.0), np.linspace(0, 2, 5))
    assert np.ptp(traj.energy) < 1e-9 and np.ptp(traj.jellett) < 1e-9  # a frictionless launch conserves both


# ---- one way to pass a top --------------------------------------------------------------------------------------

PHYSICS = [
    "averaged_rates",
    "contact_resultants",
    "equilibrium_branches",
    "nutation_boundaries",
    "organising_curves",
    "lambda_continuation",
    "stability_chart",
    "vertical_thresholds",
    "boundary_topology",
    "boundary_transitions",
    "invert",
    "outcome",
    "predicted_final",
    "slide_stick_ratio",
    "classify",
    "continuation",
    "locus",
]
SEED = {"alpha": 0.2, "mu": 2.25, "rho": 0.07, "eps": 0.05}  # the seed's top (paper, section 5), written here by hand


@pytest.mark.parametrize("name", PHYSICS)
def test_every_physics_function_takes_a_top_and_the_seed_defaults(name):
    import inspect

    fn = getattr(tb, name)
    sig = inspect.signature(fn)
    assert "top" in sig.parameters and sig.parameters["top"].kind is inspect.Parameter.KEYWORD_ONLY
    first = next(iter(sig.parameters))
    assert first == "law" or name == "slide_stick_ratio"
    for key, value in SEED.items():
        if key in fn.takes_top:  # the top's parameters the function takes (averaged_rates' eps is its own option)
            assert sig.parameters[key].default == value, key
    assert set(fn.takes_top) >= ({"alpha", "mu"} if name != "contact_resultants" else {"rho"})


def _same(a, b):
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if hasattr(a, "W") and hasattr(a, "theta"):
        return np.array_equal(a.W, b.W) and np.array_equal(a.theta, b.theta) and a.stop_reasons == b.stop_reasons
    return a == b


def test_top_and_keywords_give_the_same_results():
    top = tb.TopParameters(lam=1.1, alpha=0.25, mu=2.0, rho=0.1, eps=0.02)
    kw = dict(lam=1.1, alpha=0.25, mu=2.0, rho=0.1)
    r1 = tb.averaged_rates("dry", 1.5, 1.0, top=top)
    r2 = tb.averaged_rates("dry", 1.5, 1.0, **kw)
    assert all(float(r1[k]) == float(r2[k]) for k in ("W", "theta", "c", "L_rate"))
    assert _same(tb.equilibrium_branches("viscous", top=top), tb.equilibrium_branches("viscous", **kw))
    assert tb.vertical_thresholds("contensou", top=top) == tb.vertical_thresholds("contensou", **kw, eps=0.02)
    assert tb.predicted_final("viscous", spin=5.0, top=top) == tb.predicted_final(
        "viscous", lam=1.1, spin=5.0, alpha=0.25, mu=2.0
    )
    assert tb.classify("dry", top=top) == tb.classify("dry", **kw)
    fam = dict(vary="L", range=(0.5, 5.0), lam=1.1)  # lam stays explicit: it is often the varied parameter
    assert _same(tb.continuation("viscous", **fam, top=top), tb.continuation("viscous", **fam, alpha=0.25, mu=2.0))
    F1, M1 = tb.contact_resultants("contensou", 0.3, 2.0, top=top)
    F2, M2 = tb.contact_resultants("contensou", 0.3, 2.0, rho=0.1)
    assert F1 == F2 and M1 == M2
    # a function without lam takes the rest of the top (its lam is not used)
    a = tb.lambda_continuation("viscous", L=3.0, top=top)
    b = tb.lambda_continuation("viscous", L=3.0, alpha=0.25, mu=2.0, rho=0.1)
    assert _same(a, b)


def test_the_defaults_are_the_seed_top():
    seed = tb.TopParameters(lam=0.9)
    assert _same(tb.equilibrium_branches("dry", lam=0.9), tb.equilibrium_branches("dry", top=seed))
    assert tb.TOP_DEFAULTS == SEED


def test_a_keyword_that_disagrees_with_the_top_is_an_error_one_that_agrees_is_not():
    top = tb.TopParameters(lam=1.1, alpha=0.25)
    with pytest.raises(tb.ParameterError, match=r"alpha = 0.3 conflicts with top.alpha = 0.25"):
        tb.vertical_thresholds("viscous", top=top, alpha=0.3)
    assert tb.vertical_thresholds("viscous", top=top, alpha=0.25) == tb.vertical_thresholds("viscous", top=top)
    with pytest.raises(tb.ParameterError, match="top must be a TopParameters"):
        tb.vertical_thresholds("viscous", top={"lam": 1.1})
    physical = tb.from_physical(
        radius=0.0125, com_offset=0.0022, mass=0.012, A=6.8e-7, C=6.1e-7, friction_coefficient=0.3
    )
    with pytest.raises(tb.ParameterError, match=r"top.parameters\(law\)"):
        tb.vertical_thresholds("dry", top=physical)


def test_law_is_the_name_of_the_friction_law_and_model_a_deprecated_alias():
    expected = tb.vertical_thresholds("viscous", lam=1.1)
    assert tb.vertical_thresholds(law="viscous", lam=1.1) == expected
    with pytest.warns(DeprecationWarning, match="model=.*deprecated.*law"):
        assert tb.vertical_thresholds(model="viscous", lam=1.1) == expected
    with pytest.raises(TypeError, match="friction law twice"):
        tb.vertical_thresholds("viscous", law="dry", lam=1.1)


def test_the_seed_top_is_written_once():
    """Every default of the top (TopParameters, the study file's top section, the helpers that take loose
    keywords, the figures' captions) comes from one place: no other source file spells out the seed's mu."""
    import ast
    import inspect
    from pathlib import Path

    from tippe_bif.analysis import outcome, vertical
    from tippe_bif.study.schema import Top

    assert Top().model_dump(include={"alpha", "mu", "rho", "eps"}) == SEED
    assert inspect.signature(vertical.linearisation).parameters["mu"].default == SEED["mu"]
    assert inspect.signature(outcome.threshold_rule).parameters["alpha"].default == SEED["alpha"]
    src = Path(tb.__file__).parent
    spelled = [
        f"{p.relative_to(src)}:{node.lineno}"
        for p in sorted(src.rglob("*.py"))
        if p.name != "defaults.py"
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
        if isinstance(node, ast.Constant) and type(node.value) is float and node.value in (2.25, 0.07)
    ]
    assert spelled == []


def test_the_default_window_is_defined_once():
    from tippe_bif.analysis import curves
    from tippe_bif.plots import _common
    from tippe_bif.study.schema import Window

    assert tb.DEFAULT_WINDOW == (-5.0, 5.0, 0.05, math.pi - 0.05)
    assert _common.DEFAULT_WINDOW is tb.DEFAULT_WINDOW and curves.DEFAULT_WINDOW is tb.DEFAULT_WINDOW
    assert Window().as_tuple() == tb.DEFAULT_WINDOW


# ---- results as frozen types with short reprs ----------------------------------------------------------------


def test_averaged_rates_is_a_frozen_mapping_with_floats_for_a_point():
    import dataclasses

    r = tb.averaged_rates("viscous", 1.5, 1.0, lam=1.1)
    assert isinstance(r, tb.AveragedRates)
    assert all(type(r[k]) is np.float64 for k in r)  # floats, not 0-d arrays
    assert r["W"] == r.W and r["c"] == r.c and dict(r).keys() == {"W", "theta", "c", "U", "L", "L_rate", "omega0"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.W = 0.0  # type: ignore[misc]
    grid = tb.averaged_rates("viscous", np.linspace(-3, 3, 81)[:, None], np.linspace(0.1, 3.0, 81), lam=1.1, c=0.1)
    assert grid.W.shape == (81, 81) and set(grid) >= {"W0", "theta0"}
    assert "array(" not in repr(grid) and len(repr(grid)) < 200 and "(81, 81)" in repr(grid)


def test_averaged_rates_eps_returns_the_rates_at_that_eps():
    per_eps = tb.averaged_rates("dry", 1.5, 1.0, lam=1.1, c=0.05)
    at = tb.averaged_rates("dry", 1.5, 1.0, lam=1.1, c=0.05, eps=0.02)
    for k in ("W", "theta", "c", "L_rate", "W0", "theta0"):
        assert at[k] == 0.02 * per_eps[k]
    for k in ("U", "L", "omega0"):  # not rates
        assert at[k] == per_eps[k]
    assert at.eps == 0.02 and per_eps.eps is None and "eps=0.02" in repr(at)
    # the eps of a top is not used (a top always has one): the rates stay per unit eps
    assert tb.averaged_rates("dry", 1.5, 1.0, top=tb.TopParameters(lam=1.1, eps=0.3)).W == per_eps.W0
    with pytest.raises(tb.ParameterError, match="eps"):
        tb.averaged_rates("dry", 1.5, 1.0, lam=1.1, eps=-1.0)


def test_vertical_thresholds_is_a_frozen_type_read_also_as_a_dict():
    th = tb.vertical_thresholds("viscous", lam=1.1)
    assert isinstance(th, tb.VerticalThresholds)
    assert th["upright"] == th.upright and th.get("inverted") == th.inverted
    assert th == {"upright": th.upright, "inverted": th.inverted}
    # closed forms of the rolling family's vertical spins (docs/theory.md): n_up = 1/sqrt(lam(1 - alpha) - ...)
    none_side = tb.vertical_thresholds("viscous", lam=0.6)
    assert none_side.inverted is None and "inverted=None" in repr(none_side)


def test_stability_chart_says_why_it_is_empty_and_unpacks_as_before():
    chart = tb.stability_chart("contensou", lam_range=(0.8, 1.2))
    assert isinstance(chart, tb.StabilityChart)
    loci, points = chart
    assert loci == [] and points == [] and chart[0] is chart.loci
    assert "pivot torque" in chart.note and "Jellett" in chart.note
    full = tb.stability_chart("viscous", lam_range=(0.8, 1.2))
    assert full.note == "" and {lc.label for lc in full.loci} >= {"BP0", "BPpi", "LP"}
    assert "array(" not in repr(full) and len(repr(full)) < 200


def test_curve_reprs_are_one_line_summaries():
    eq = tb.equilibrium_branches("viscous", lam=1.1)
    text = repr(eq[0])
    assert "array(" not in text and "\\n" not in text and f"{len(eq[0])} points" in text and "LP" in text


def test_the_readme_python_examples_run_and_print_what_the_readme_says():
    import contextlib
    import io
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    assert len(blocks) >= 2
    outputs = []
    for code in blocks:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            exec(compile(code, "README.md", "exec"), {})
        outputs.append(buf.getvalue())
    desk = [[float(v) for v in line.replace(" s", "").split()] for line in outputs[0].splitlines()]
    documented = [0.176, 2.757, 0.897, 0.024, 0.3, 0.0512]  # the README's comment on that print
    assert [round(v, len(str(d).split(".")[1])) for v, d in zip(desk[0], documented, strict=True)] == documented
    assert [round(v) for v in desk[1]] == [301, 935]
    # the desk top launched at 2000 rpm: exact Coulomb friction sticks and rolls, the Hertz disc inverts it
    launch = outputs[1].splitlines()
    assert abs(float(launch[0].split()[4]) - 8.05e-05) < 5e-8  # the Hertz contact radius, m
    assert launch[1].startswith("dry upright ") and launch[1].endswith(" None")
    assert launch[2].startswith("contensou_exact inverted ")
    assert abs(float(launch[2].split()[-1]) - 0.577) < 5e-4  # seconds to pass the horizontal
    api = outputs[2].splitlines()
    assert api[0].startswith("-3.32") and api[0].endswith("['LP', 'LP']")
    assert api[1].startswith("[('BP', 1.0417), ('BP', 1.1719)] VerticalThresholds(upright=2.3094")


# ---- input validation at the entry points ---------------------------------------------------------------------

DESK = dict(radius=0.0125, com_offset=0.0022, mass=0.012, A=6.8e-7, C=6.1e-7, friction_coefficient=0.3)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"radius": "0.015"}, r"^radius must be a positive number \(m\); got '0.015'$"),
        ({"mass": True}, r"^mass must be a positive number \(kg\); got True$"),
        ({"A": 8.21}, r"^A = 8.21 kg m\^2 is implausible .* A/\(m R\^2\) = 4.38e\+06, allowed \[0.05, 2\]"),
        ({"friction_coefficient": 5}, r"^friction_coefficient = 5 is implausible for a top: allowed \(0, 2\]"),
        ({"contact_radius": 0.02}, r"^contact_radius = 0.02 m must be smaller than radius"),
    ],
)
def test_from_physical_and_a_direct_physical_top_reject_what_a_study_file_rejects(change, message):
    with pytest.raises(ValueError, match=message):
        tb.from_physical(**(DESK | change))
    with pytest.raises(ValueError, match=message):
        tb.PhysicalTop(**(DESK | change))  # built directly: the same validation
    key = next(iter(change))
    text = "name: t\nmodels: [dry]\nlambdas: [0.9]\ncompute: [equilibria]\ntop:\n  physical:\n" + "".join(
        f"    {k}: {v!r}\n" if isinstance(v, str) else f"    {k}: {str(v).lower() if isinstance(v, bool) else v}\n"
        for k, v in (DESK | change).items()
    )
    from tippe_bif.study import StudyError, load_study_text

    with pytest.raises(StudyError, match=f"physical.{key}"):
        load_study_text(text, "t.yaml")


def test_the_desk_top_of_the_readme_passes_and_the_bands_hold_for_balls():
    top = tb.from_physical(**DESK)
    assert 0.05 <= top.A / (top.mass * top.radius**2) <= 2.0
    # a solid ball (A = 2/5 m R^2 about its centre) and a thin shell (2/3) are inside the band by construction
    for ratio in (0.4, 2.0 / 3.0):
        m, R, a = 0.01, 0.015, 0.001
        ball = tb.from_physical(
            radius=R, com_offset=a, mass=m, A=ratio * m * R**2, C=ratio * m * R**2, moments_about="sphere_centre"
        )
        assert ball.mu == pytest.approx(m * R**2 / (ratio * m * R**2 - m * a**2))


def test_parameters_of_a_top_without_a_friction_coefficient_invent_no_eps():
    no_friction = tb.from_physical(**(DESK | {"friction_coefficient": None}))
    with pytest.raises(ValueError, match="^eps: this top has neither friction_coefficient nor viscous_coefficient"):
        no_friction.parameters()
    assert tb.from_physical(**DESK).parameters().eps == 0.3
    p = tb.from_physical(**DESK).parameters("dry")
    expected = dict(lam=6.1e-7 / 6.8e-7, alpha=0.0022 / 0.0125, mu=0.012 * 0.0125**2 / 6.8e-7, rho=0.0, eps=0.3)
    assert p.as_dict() == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.zeros(3), tb.TopParameters(lam=1.1), [0.0, 1.0]), r"^x0 must be 8 finite numbers \(V_GX, .*shape \(3,\)"),
        ((None, {"lam": 1.1}, [0.0, 1.0]), r"^top must be a TopParameters.*got dict$"),  # `params` until issue 19
        ((None, tb.TopParameters(lam=1.1), 3.0), r"^t_grid must be a 1-d strictly increasing array"),
        ((None, tb.TopParameters(lam=1.1), [1.0, 0.5]), r"^t_grid must be a 1-d strictly increasing array"),
    ],
)
def test_simulate_bad_input_is_a_clear_one_line_error(args, message):
    x0, params, t_grid = args
    x0 = tb.launch_state(5.0, 0.1) if x0 is None else x0
    with pytest.raises(ValueError, match=message) as info:
        tb.simulate("viscous", x0, params, t_grid)
    assert "\n" not in str(info.value)


def test_outcome_logs_its_progress(caplog):
    import logging

    with caplog.at_level(logging.INFO, logger="tippe_bif"):
        tb.outcome("viscous", lam=1.1, spin=5.0, t_max=30.0)
    lines = [r.getMessage() for r in caplog.records if r.name == "tippe_bif.analysis.outcome"]
    assert lines and all(line.startswith("outcome(viscous, lam=1.1, spin=5): t = ") for line in lines)


def test_simulate_takes_the_top_as_every_physics_function_does():
    x0, t = tb.launch_state(5.0, 0.1), np.linspace(0.0, 2.0, 5)
    top = tb.TopParameters(lam=1.1, eps=0.02)
    positional = tb.simulate("viscous", x0, top, t)
    by_keyword = tb.simulate("viscous", x0, top=top, t_grid=t)
    loose = tb.simulate("viscous", x0, t_grid=t, lam=1.1, eps=0.02)  # the other parameters: TOP_DEFAULTS
    with pytest.warns(DeprecationWarning, match=r"simulate\(params=...\) is deprecated"):
        old = tb.simulate("viscous", x0, params=top, t_grid=t)
    with pytest.warns(DeprecationWarning, match=r"simulate\(model=...\) is deprecated: the friction law is `law`"):
        old_law = tb.simulate(model="viscous", x0=x0, top=top, t_grid=t)
    with pytest.raises(tb.ParameterError, match=r"top must be a TopParameters.*top.parameters\(law\)"):
        tb.simulate("dry", x0, top=tb.from_physical(**DESK), t_grid=t)
    for other in (by_keyword, loose, old, old_law):
        assert np.array_equal(other.x, positional.x) and other.params == positional.params
    with pytest.raises(tb.ParameterError, match="lam = 1.2 conflicts with top.lam = 1.1"):
        tb.simulate("viscous", x0, top, t, lam=1.2)
    with pytest.raises(ValueError, match="^simulate needs the top"):
        tb.simulate("viscous", x0, t_grid=t)
