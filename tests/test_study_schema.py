"""The study schema: shipped studies, defaults, normalisation and the one-line error messages."""

from __future__ import annotations

import math

import pytest

from test_study_helpers import FULL_STUDY, STUDIES
from tippe_bif.model.friction import MODEL_NAMES
from tippe_bif.model.parameters import PARAMETER_RANGES
from tippe_bif.study import COMPUTE_ITEMS, Study, StudyError, load_study, load_study_text

SHIPPED = sorted(STUDIES.glob("*.yaml"))


def test_the_four_studies_are_shipped():
    assert {p.name for p in SHIPPED} >= {"smoke.yaml", "paper.yaml", "lambda_sweep.yaml", "validate.yaml"}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_study_validates(path):
    study = load_study(path)
    assert study.name == path.stem
    assert study.enabled_outputs()


def test_paper_study_matches_the_seed():
    s = load_study(STUDIES / "paper.yaml")
    assert (s.top.alpha, s.top.mu, s.top.rho, s.top.eps) == (0.2, 2.25, 0.07, 0.05)
    assert s.lambdas == [0.6, 0.9, 1.1, 1.5]
    assert s.models == ["viscous", "dry", "contensou"]  # the seed's three laws (MODEL_NAMES adds the exact Contensou)
    assert s.compute.phase_portraits and s.compute.comparison


def test_lambda_sweep_and_validate_studies():
    s = load_study(STUDIES / "lambda_sweep.yaml")
    assert s.lambda_range.min == 0.6 and s.lambda_range.max == 1.5
    vals = s.range_lambdas()
    assert vals[0] == 0.6 and vals[-1] == 1.5 and len(vals) == 91
    assert s.compute.lambda_continuation and s.compute.stability_chart
    v = load_study(STUDIES / "validate.yaml")
    assert v.lambdas == [0.6, 0.9, 1.1, 1.5] and v.enabled_outputs() == ["validation"]


def test_smoke_study_is_small():
    s = load_study(STUDIES / "smoke.yaml")
    assert len(s.models) == 1 and len(s.lambdas) == 1 and s.numerics.grid[0] * s.numerics.grid[1] <= 41 * 41


def test_full_example_with_every_key_validates_and_normalises():
    s = load_study_text(FULL_STUDY, "full.yaml")
    assert s.numerics.grid == [41, 31]
    assert s.enabled_outputs() == [
        c
        for c in COMPUTE_ITEMS
        if c not in ("validation", "boundary_topology", "friction_models", "outcome_map", "parameter_chart")
    ]  # off by default
    again = Study.model_validate(s.normalised())
    assert again == s


def test_defaults():
    s = load_study_text("name: d\nlambdas: [1]\n")
    assert (s.top.alpha, s.top.mu, s.top.rho, s.top.eps) == (0.2, 2.25, 0.07, 0.05)
    assert s.models == list(MODEL_NAMES)
    assert s.window.as_tuple() == (-5.0, 5.0, 0.05, math.pi - 0.05)
    assert s.numerics.grid == [81, 81] and s.numerics.amplitude == "paper"
    assert s.output.folder == "results" and s.output.formats == ["png", "pdf"]
    # per-lambda items on, range items off, validation off
    assert s.enabled_outputs() == ["phase_portraits", "equilibria", "nutation_boundaries", "comparison"]


def test_compute_list_and_mapping_forms():
    a = load_study_text("name: d\nlambdas: [1]\ncompute: [equilibria]\n")
    assert a.enabled_outputs() == ["equilibria"]
    b = load_study_text("name: d\nlambdas: [1]\ncompute: {phase_portraits: false, comparison: false}\n")
    assert b.enabled_outputs() == ["equilibria", "nutation_boundaries"]


def test_lambda_range_points_and_step():
    s = load_study_text("name: d\nlambda_range: {min: 0.5, max: 1.0, points: 6}\n")
    assert s.range_lambdas() == [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    s = load_study_text("name: d\nlambda_range: {min: 0.6, max: 1.5, step: 0.3}\n")
    assert s.range_lambdas() == [0.6, 0.9, 1.2, 1.5]
    assert s.enabled_outputs() == ["stability_chart"]


def _err(text):
    with pytest.raises(StudyError) as info:
        load_study_text(text, "s.yaml")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("s.yaml")
    return msg


BASE = "name: t\nlambdas: [0.9]\n"


@pytest.mark.parametrize(
    "text, expected",
    [
        (BASE + "top: {alpha: 1.5}", "s.yaml: top.alpha: must be in (0, 1); got 1.5"),
        (BASE + "top: {alpha: 1}", "s.yaml: top.alpha: must be in (0, 1); got 1"),
        (BASE + "top: {alpha: 0}", "s.yaml: top.alpha: must be in (0, 1); got 0"),
        (BASE + "top: {mu: 0}", "s.yaml: top.mu: must be in (0, inf); got 0"),
        (BASE + "top: {mu: .inf}", "s.yaml: top.mu: must be in (0, inf); got inf"),
        (BASE + "top: {rho: 1.0}", "s.yaml: top.rho: must be in [0, 1); got 1.0"),
        (BASE + "top: {rho: -0.1}", "s.yaml: top.rho: must be in [0, 1); got -0.1"),
        (BASE + "top: {eps: -0.01}", "s.yaml: top.eps: must be in [0, inf); got -0.01"),
        (BASE + "top: {alpha: .nan}", "s.yaml: top.alpha: must be in (0, 1); got nan"),
        ("name: t\nlambdas: [0.9, 0]\n", "s.yaml: lambdas[1]: must be in (0, 2]; got 0"),
        ("name: t\nlambdas: [-0.5]\n", "s.yaml: lambdas[0]: must be in (0, 2]; got -0.5"),
        ("name: t\nlambdas: [2.5]\n", "s.yaml: lambdas[0]: must be in (0, 2]; got 2.5"),
        ("name: t\nlambda_range: {min: 0, max: 1}\n", "s.yaml: lambda_range.min: must be in (0, 2]; got 0"),
        ("name: t\nlambda_range: {min: 1.2, max: 1.0}\n", "s.yaml: lambda_range.max: must be greater than min"),
        (
            BASE + "models: [dry, coulomb]",
            "s.yaml: models[1]: unknown model 'coulomb'; allowed: viscous, dry, contensou",
        ),
        (BASE + "models: [contensu]", "did you mean 'contensou'?"),
        (BASE + "top: {alpah: 0.3}", "s.yaml: top.alpah: unknown key 'alpah' (did you mean 'alpha'?)"),
        (BASE + "numerics: {gird: [3, 3]}", "s.yaml: numerics.gird: unknown key 'gird' (did you mean 'grid'?)"),
        (BASE + "windw: {}", "s.yaml: windw: unknown key 'windw' (did you mean 'window'?)"),
        (  # a key inside an item of a list section: its keys are those of the item
            BASE + "compute: [validation]\nvalidation: {starts: [{W: 1.0, theta: 1.0, cc: 0.1}]}",
            "s.yaml: validation.starts[0].cc: unknown key 'cc' (did you mean 'c'?); allowed: W, theta, c",
        ),
        (BASE + "top: {mu: big}", "s.yaml: top.mu: expected a number; got 'big'"),
        (BASE + "top: {mu: '2.25'}", "s.yaml: top.mu: expected a number; got '2.25'"),
        (BASE + "top: {mu: true}", "s.yaml: top.mu: expected a number; got True"),
        (BASE + "top: [1, 2]", "s.yaml: top: expected a mapping"),
        (BASE + "numerics: {grid: [81.5, 81]}", "s.yaml: numerics.grid[0]: expected an integer"),
        (BASE + "numerics: {grid: [81]}", "s.yaml: numerics.grid: needs at least 2 items"),
        (
            BASE + "numerics: {amplitude: energi}",
            "s.yaml: numerics.amplitude: must be one of 'paper', 'theta', 'energy' or 'action'",
        ),
        (BASE + "numerics: {ds: 1.0, ds_max: 0.05}", "s.yaml: numerics.ds: must be in [ds_min, ds_max]"),
        (BASE + "output: {formats: [png, svg]}", "s.yaml: output.formats[1]: must be one of 'png', 'pdf' or 'html'"),
        (BASE + "window: {W_min: 3, W_max: -3}", "s.yaml: window.W_max: must be greater than W_min"),
        (BASE + "window: {theta_max: 3.5}", "s.yaml: window.theta_max: must be in [0, pi]"),
        (
            BASE + "compute: [phase_portrait]",
            "s.yaml: compute[0]: unknown output 'phase_portrait' (did you mean 'phase_portraits'?)",
        ),
        (BASE + "compute: [lambda_continuation]", "s.yaml: compute.lambda_continuation: needs 'lambda_range'"),
        ("name: ../evil\nlambdas: [1]\n", "s.yaml: name: must be a folder-safe name"),
        ("lambdas: [1]\n", "s.yaml: name: required key is missing"),
        ("name: t\n", "s.yaml: lambdas: required"),
        (BASE + "top: {lam: 1}", "s.yaml: top.lam: unknown key 'lam'; lambda is not a top parameter here"),
        (BASE + "1: 2", "s.yaml: (top level): keys must be strings"),
        ("", "s.yaml: the file is empty"),
        ("# only a comment\n", "s.yaml: the file is empty"),
        ("- a\n- b\n", "s.yaml: the top level must be a mapping"),
        ("just text", "s.yaml: the top level must be a mapping"),
        ("name: t\nlambdas: [1\n", "s.yaml:3:1: YAML syntax error"),
        ("name: t\nname: u\nlambdas: [1]\n", "s.yaml:2:1: YAML syntax error: duplicate key 'name'"),
        ("name: t\nwhen: 2020-13-45\n", "s.yaml:2:7: YAML syntax error: cannot read value"),
    ],
)
def test_error_messages_are_one_line_and_name_the_key(text, expected):
    assert expected in _err(text)


def test_ranges_come_from_parameters_module(monkeypatch):
    """The schema has no copy of the ranges: changing PARAMETER_RANGES changes what it accepts."""
    monkeypatch.setitem(PARAMETER_RANGES, "alpha", (0.0, False, 0.5, False, "test"))
    assert "top.alpha: must be in (0, 0.5); got 0.6" in _err(BASE + "top: {alpha: 0.6}")


def test_boundary_topology_needs_a_lambda_range():
    text = "name: t\nlambdas: [0.9]\ncompute: [boundary_topology]\n"
    with pytest.raises(StudyError, match="compute.boundary_topology.*lambda_range"):
        load_study_text(text, "t.yaml")
    s = load_study_text(
        "name: t\nlambda_range: {min: 0.8, max: 1.0, step: 0.1}\ncompute: [boundary_topology]\n", "t.yaml"
    )
    assert s.enabled_outputs() == ["boundary_topology"]


def test_a_typo_in_top_physical_reports_the_did_you_mean_not_the_missing_key():
    from tippe_bif.study import StudyError, load_study_text

    text = (
        "name: t\nmodels: [dry]\nlambdas: [0.9]\ncompute: [equilibria]\ntop:\n  physical: {radius: 0.0125, "
        "com_offset: 0.0022, mas: 0.012, A: 6.8e-7, C: 6.1e-7, friction_coefficient: 0.3}\n"
    )
    with pytest.raises(StudyError, match=r"top.physical.mas: unknown key 'mas' \(did you mean 'mass'\?\)"):
        load_study_text(text, "t.yaml")
