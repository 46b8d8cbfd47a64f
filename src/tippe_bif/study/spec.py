"""The study as the products see it: `StudySpec`, every section of the file validated, the physical top resolved;
the compute section is left to `tippe_bif.study.schema.Study`, which is made from the product list.

The products (`tippe_bif.study.products`) import this module and the schema imports the products, so the
dependency runs one way: sections -> spec -> products -> schema.
"""

from __future__ import annotations

import re
from typing import Any

from pydantic import Field, field_validator, model_validator

from tippe_bif.model.friction import MODEL_NAMES
from tippe_bif.study.keys import _did_you_mean, _KeyError, _short, physical_error_key
from tippe_bif.study.sections import (
    SLUG_PATTERN,
    Execution,
    LambdaContinuation,
    LambdaRange,
    Numerics,
    OutcomeMap,
    Output,
    ParameterChart,
    Top,
    Validation,
    Window,
    _check_physical,
    _Section,
)


class StudySpec(_Section):
    """A study as the products read it: every section validated, `compute` not resolved yet (that is
    `tippe_bif.study.schema.Study`, which knows the products).  See `tippe_bif.study.schema` for the file format."""

    name: str
    description: str | None = None
    top: Top = Field(default_factory=Top)
    models: list[str] = Field(default_factory=lambda: list(MODEL_NAMES), min_length=1)
    lambdas: list[float] | None = Field(None, min_length=1)
    lambda_range: LambdaRange | None = None
    window: Window = Field(default_factory=Window)
    compute: Any = None  # the compute section: its type, made from the product list, is given by Study
    lambda_continuation: LambdaContinuation | None = None
    validation: Validation | None = None
    numerics: Numerics = Field(default_factory=Numerics)
    output: Output = Field(default_factory=lambda: Output())  # type: ignore[call-arg]  # defaults in Output
    execution: Execution = Field(default_factory=lambda: Execution())
    outcome_map: OutcomeMap | None = None
    parameter_chart: ParameterChart | None = None

    @field_validator("name")
    @classmethod
    def _slug(cls, v):
        if not re.match(SLUG_PATTERN, v):
            raise ValueError(
                "must be a folder-safe name: 1-64 letters, digits, '_', '-', '.', starting and ending "
                f"with a letter or digit; got {_short(v)}"
            )
        return v

    @field_validator("models")
    @classmethod
    def _models(cls, v):
        allowed = ", ".join(MODEL_NAMES)
        for i, m in enumerate(v):
            if m not in MODEL_NAMES:
                raise _KeyError(
                    f"[{i}]", f"unknown model {m!r}{_did_you_mean(m, MODEL_NAMES)}; allowed: {allowed}", join=""
                )
            if m in v[:i]:
                raise _KeyError(f"[{i}]", f"model {m!r} is listed twice", join="")
        return v

    @field_validator("lambdas")
    @classmethod
    def _lambdas(cls, v):
        if v is None:
            return v
        for i, x in enumerate(v):
            try:
                _check_physical("lam", x)
            except ValueError as exc:
                raise _KeyError(f"[{i}]", str(exc), join="") from None
            if x in v[:i]:
                raise _KeyError(f"[{i}]", f"lambda {x!r} is listed twice", join="")
        return v

    @model_validator(mode="after")
    def _physical_and_lambdas(self):

        phys = self.top.physical_top()
        if phys is not None:
            if self.lambdas is not None:
                raise _KeyError(
                    "lambdas",
                    f"is fixed by top.physical (C/A = {phys.lam:.6g}); remove 'lambdas' (lambda_range may still "
                    "be given for a continuation in lambda)",
                )
            object.__setattr__(self, "lambdas", [phys.lam])
            for model in self.models:
                try:
                    phys.eps_for(model)
                except ValueError as exc:
                    raise _KeyError(
                        physical_error_key(exc, "top.physical"), f"{exc} (model {model!r} is listed)"
                    ) from None
        if self.lambdas is None and self.lambda_range is None and self.outcome_map is None and not self.parameter_chart:
            raise _KeyError(
                "lambdas",
                "required: give 'lambdas' (a list of lambda values) and/or 'lambda_range' (or 'outcome_map', "
                "'parameter_chart')",
            )
        return self

    # ----- conveniences for the runner
    def enabled_outputs(self) -> list[str]:
        return self.compute.enabled()

    def range_lambdas(self) -> list[float]:
        return self.lambda_range.values() if self.lambda_range is not None else []

    def top_parameters(self, lam: float, model: str | None = None):
        """The validated TopParameters at lam (eps of `model` for a physical top; `top.eps` otherwise)."""
        from tippe_bif.model.parameters import TopParameters

        eps = self.top.eps if model is None else self.top.eps_for(model)
        return TopParameters(lam, alpha=self.top.alpha, mu=self.top.mu, rho=self.top.rho, eps=eps)

    def normalised(self) -> dict[str, Any]:
        """The study as it will run, with every default filled in (JSON-ready)."""
        return self.model_dump(mode="json")


__all__ = ["StudySpec"]
