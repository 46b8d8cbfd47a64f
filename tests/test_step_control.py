"""numerics.ds, ds_min, ds_max and max_points reach the continuations, or the study file is rejected.

Checked from outside: a branch limited to max_points stops with the recorded reason "max points" and has
that many points per direction; a smaller maximal step gives a denser branch on the same curve (every point on
the closed-form rolling family to 1e-9); a study whose items would not use the keys is a one-line error.
"""

from __future__ import annotations

import numpy as np
import pytest

import tippe_bif as tb
from tippe_bif.study import StudyError, load_study_text

ALPHA = 0.2


def _jellett_of_rolling(W, theta):
    """L = upsilon - alpha u of the regular precession, closed form (u = W cos - 1/W, upsilon = W - cos/W)."""
    u = W * np.cos(theta) - 1 / W
    upsilon = W - np.cos(theta) / W
    return upsilon - ALPHA * u


def test_max_points_and_max_step_reach_the_lambda_continuation():
    coarse = tb.lambda_continuation("viscous", L=3.0)
    fine = tb.lambda_continuation("viscous", L=3.0, continuation={"max_step": 0.005})
    assert sum(map(len, fine)) > 3 * sum(map(len, coarse))
    for br in fine:
        assert np.max(np.abs(_jellett_of_rolling(br.W, br.theta) - 3.0)) < 1e-9
    capped = tb.equilibrium_branches("viscous", lam=1.1, continuation={"max_points": 7})
    assert all(len(b) <= 2 * 7 for b in capped) and any("max points" in b.stop_reasons for b in capped)


def test_unknown_step_key_is_an_error():
    with pytest.raises(ValueError, match="unknown key"):
        tb.lambda_continuation("viscous", L=3.0, continuation={"step": 0.1})


BASE = "name: s\nmodels: [viscous]\nlambdas: [1.1]\n"


def test_study_step_control_reaches_the_curve_units():
    from tippe_bif.study.products import TASKS

    study = load_study_text(BASE + "compute: [equilibria]\nnumerics: {max_points: 9, ds_max: 0.2}\n", "s.yaml")
    (unit,) = TASKS["equilibria"].units(study, "viscous", 1.1)
    assert unit.kwargs["continuation"] == {"max_step": 0.2, "max_points": 9}
    default = load_study_text(BASE + "compute: [equilibria]\n", "s.yaml")
    (unit,) = TASKS["equilibria"].units(default, "viscous", 1.1)
    assert "continuation" not in unit.kwargs  # default runs keep the adaptive defaults (and their cache keys)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "lambda_range: {min: 0.6, max: 1.5}\ncompute: [boundary_topology]\nnumerics: {ds: 0.01}\n",
            "s.yaml: numerics.ds: does not reach boundary_topology",
        ),
        ("compute: [phase_portraits]\nnumerics: {ds: 1.0, ds_max: 0.05}\n", "s.yaml: numerics.ds: must be in"),
    ],
)
def test_step_control_that_would_not_be_used_is_rejected(text, message):
    with pytest.raises(StudyError) as info:
        load_study_text(BASE + text, "s.yaml")
    assert str(info.value).startswith(message), str(info.value)
