"""Validation starts chosen in the study file reach the full and averaged runs; the figure says why a run stopped."""

from __future__ import annotations

import pytest

from tippe_bif.study import StudyError, load_study_text

BASE = "name: v\nmodels: [dry]\nlambdas: [0.9]\n"


def test_starts_from_the_study_reach_the_validation_unit():
    from tippe_bif.study.products import TASKS

    study = load_study_text(
        BASE + "compute: [validation]\nvalidation: {starts: [{W: 1.5, theta: 0.6, c: 0.1}], t_max: 40}\n", "s.yaml"
    )
    unit = TASKS["validation"].units(study, "dry", 0.9)[0]
    assert unit.kwargs["starts"] == [[1.5, 0.6, 0.1]] and unit.kwargs["t_max"] == 40


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("compute: [phase_portraits]\nvalidation: {t_max: 10}\n", "s.yaml: validation: is used by compute.validation"),
        ("compute: [validation]\nvalidation: {starts: [{W: 0, theta: 1, c: 0.1}]}\n", "s.yaml: validation.starts[0].W"),
        (
            "compute: [validation]\nvalidation: {starts: [{W: 1, theta: 3.2, c: 0.1}]}\n",
            "s.yaml: validation.starts[0].theta",
        ),
        (
            "compute: [validation]\nvalidation: {starts: [{W: 1, theta: 1}]}\n",
            "s.yaml: validation.starts[0].c: required",
        ),
    ],
)
def test_bad_validation_sections_name_the_key(text, message):
    with pytest.raises(StudyError) as info:
        load_study_text(BASE + text, "s.yaml")
    assert str(info.value).startswith(message), str(info.value)


def test_stop_reasons_are_put_in_words_on_the_figure():
    from tippe_bif.plots.validation import _short_reason

    assert _short_reason("reached end") == ""
    assert "vertical" in _short_reason("left the domain: sin(Theta) = 0")
    assert "sliding set" in _short_reason("reached the sliding set U = 0 at t = 1.3: (W, Theta) at rest")
