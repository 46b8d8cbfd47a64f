"""The curves of the averaged system, by their old address: a re-export of the modules that compute them.

`plane_curves` (equilibria, nutation boundaries, organising curves in the (W, Theta) plane), `lambda_family`
(the rolling family continued in lam), `stability_chart` (the loci in (lam, L)), `tracing` (what they share:
step control, stability flags, the seed tracer); the curve type is `tippe_bif.curve` (with its notebook
display: `tippe_bif.display.CurveBranch`).  Import from those modules; this one keeps older imports working.
"""

from __future__ import annotations

from tippe_bif.analysis.lambda_family import family_special_points, lambda_continuation
from tippe_bif.analysis.plane_curves import (
    DEFAULT_GRID,
    equilibrium_branches,
    nutation_boundaries,
    nutation_boundary_family,
    organising_curves,
)
from tippe_bif.analysis.stability_chart import NO_CHART_NOTE, Locus, StabilityChart, stability_chart
from tippe_bif.analysis.tracing import (
    LAMBDA_CONTINUATION_SETTINGS,
    STEP_CONTROL_KEYS,
    trace_from_seeds,
    with_step_control,
)
from tippe_bif.curve import CurvePoint
from tippe_bif.display import CurveBranch
from tippe_bif.model.parameters import DEFAULT_WINDOW

__all__ = [
    "DEFAULT_GRID",
    "DEFAULT_WINDOW",
    "LAMBDA_CONTINUATION_SETTINGS",
    "NO_CHART_NOTE",
    "STEP_CONTROL_KEYS",
    "CurveBranch",
    "CurvePoint",
    "Locus",
    "StabilityChart",
    "equilibrium_branches",
    "family_special_points",
    "lambda_continuation",
    "nutation_boundaries",
    "nutation_boundary_family",
    "organising_curves",
    "stability_chart",
    "trace_from_seeds",
    "with_step_control",
]
