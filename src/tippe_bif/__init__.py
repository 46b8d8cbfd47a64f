"""tippe_bif: averaged dynamics, continuation and bifurcation diagrams of the tippe top.

Layers, importing downward only:
  model/         parameters, friction laws, full equations, evolutionary variables, averaged fields (CasADi, no I/O)
  numerics/      a continuation core that knows nothing of tops
  analysis/      the top's curves and simulations, built from the two above
  plots, study/, cli   figures, study files, data files, the command line

Public API (numpy in, numpy out):
  averaged_rates, equilibrium_branches, nutation_boundaries, organising_curves, lambda_continuation,
  stability_chart, vertical_thresholds, boundary_transitions, simulate, invert, outcome, continuation (in any
  parameter), locus (two-parameter loci of special points), classify (the top's place in the (alpha, lam)
  classification), ...
Every physics function takes the friction law first (`law`) and the top as keywords lam, alpha, mu, rho[, eps] or
as top=TopParameters(...), with the defaults of TopParameters (`takes_top`, tippe_bif.model.parameters).
"""

import logging
from typing import TYPE_CHECKING, Any

from tippe_bif._version import __version__

# The public names are imported on first use (PEP 562): `import tippe_bif` and the command line start without
# loading CasADi, which only the computations need.  A new public name goes into _EXPORTS (and the TYPE_CHECKING
# imports below, for type checkers and editors).
_EXPORTS = {
    "DEFAULT_WINDOW": "tippe_bif.defaults",
    "equilibrium_branches": "tippe_bif.analysis.plane_curves",
    "lambda_continuation": "tippe_bif.analysis.lambda_family",
    "nutation_boundaries": "tippe_bif.analysis.plane_curves",
    "organising_curves": "tippe_bif.analysis.plane_curves",
    "stability_chart": "tippe_bif.analysis.stability_chart",
    "StabilityChart": "tippe_bif.analysis.stability_chart",
    "CurveBranch": "tippe_bif.display",
    "CurvePoint": "tippe_bif.curve",
    "Curve": "tippe_bif.curve",
    "invert": "tippe_bif.analysis.inversion",
    "simulate": "tippe_bif.analysis.simulation",
    "simulate_newton_euler": "tippe_bif.analysis.simulation",
    "STATE_NAMES": "tippe_bif.model.equations",
    "launch_state": "tippe_bif.model.equations",
    "regular_precession_state": "tippe_bif.model.equations",
    "vertical_thresholds": "tippe_bif.analysis.vertical",
    "VerticalThresholds": "tippe_bif.analysis.vertical",
    "AMPLITUDE_MEASURES": "tippe_bif.model.averaged",
    "averaged_rates": "tippe_bif.model.averaged",
    "AveragedRates": "tippe_bif.model.averaged",
    "FRICTION_LAWS": "tippe_bif.model.friction",
    "MODEL_NAMES": "tippe_bif.model.friction",
    "get_friction_law": "tippe_bif.model.friction",
    "ParameterError": "tippe_bif.model.parameters",
    "NumericsError": "tippe_bif.numerics.errors",
    "AnalysisError": "tippe_bif.analysis.errors",
    "KeyedError": "tippe_bif.errors",
    "TopParameters": "tippe_bif.model.parameters",
    "TOP_DEFAULTS": "tippe_bif.model.parameters",
    "takes_top": "tippe_bif.model.parameters",
    "PhysicalTop": "tippe_bif.model.physical",
    "from_physical": "tippe_bif.model.physical",
    "moments_about_centre_of_mass": "tippe_bif.model.physical",
    "hertz_contact_radius": "tippe_bif.model.physical",
    "boundary_topology": "tippe_bif.analysis.transitions",
    "boundary_transitions": "tippe_bif.analysis.transitions",
    "contact_resultants": "tippe_bif.model.friction",
    "Outcome": "tippe_bif.analysis.outcome",
    "outcome": "tippe_bif.analysis.outcome",
    "predicted_final": "tippe_bif.analysis.outcome",
    "slide_stick_ratio": "tippe_bif.analysis.sticking",
    "stick_ratio": "tippe_bif.analysis.sticking",
    "continuation": "tippe_bif.analysis.parameter_space",
    "locus": "tippe_bif.analysis.parameter_space",
    "ParameterLocus": "tippe_bif.analysis.parameter_space",
    "classify": "tippe_bif.analysis.classification",
    "Classification": "tippe_bif.analysis.classification",
    "RefinedGrid": "tippe_bif.analysis.refinement",
    "refine_grid": "tippe_bif.analysis.refinement",
    "fine_classes": "tippe_bif.analysis.refinement",
    "OutcomeGrid": "tippe_bif.analysis.outcome_grid",
    "outcome_grid": "tippe_bif.analysis.outcome_grid",
    "CurveList": "tippe_bif.display",
    "write_explorer": "tippe_bif.explorer",
    "Phase": "tippe_bif.analysis.stick_slip",
    "simulate_stick_slip": "tippe_bif.analysis.stick_slip",
}

if TYPE_CHECKING:
    from tippe_bif.analysis.classification import Classification, classify
    from tippe_bif.analysis.errors import AnalysisError
    from tippe_bif.analysis.inversion import invert
    from tippe_bif.analysis.lambda_family import lambda_continuation
    from tippe_bif.analysis.outcome import Outcome, outcome, predicted_final
    from tippe_bif.analysis.outcome_grid import OutcomeGrid, outcome_grid
    from tippe_bif.analysis.parameter_space import ParameterLocus, continuation, locus
    from tippe_bif.analysis.plane_curves import equilibrium_branches, nutation_boundaries, organising_curves
    from tippe_bif.analysis.refinement import RefinedGrid, fine_classes, refine_grid
    from tippe_bif.analysis.simulation import simulate, simulate_newton_euler
    from tippe_bif.analysis.stability_chart import StabilityChart, stability_chart
    from tippe_bif.analysis.stick_slip import Phase, simulate_stick_slip
    from tippe_bif.analysis.sticking import slide_stick_ratio, stick_ratio
    from tippe_bif.analysis.transitions import boundary_topology, boundary_transitions
    from tippe_bif.analysis.vertical import VerticalThresholds, vertical_thresholds
    from tippe_bif.curve import Curve, CurvePoint
    from tippe_bif.defaults import DEFAULT_WINDOW
    from tippe_bif.display import CurveBranch, CurveList
    from tippe_bif.errors import KeyedError
    from tippe_bif.explorer import write_explorer
    from tippe_bif.model.averaged import AMPLITUDE_MEASURES, AveragedRates, averaged_rates
    from tippe_bif.model.equations import STATE_NAMES, launch_state, regular_precession_state
    from tippe_bif.model.friction import FRICTION_LAWS, MODEL_NAMES, contact_resultants, get_friction_law
    from tippe_bif.model.parameters import TOP_DEFAULTS, ParameterError, TopParameters, takes_top
    from tippe_bif.model.physical import PhysicalTop, from_physical, hertz_contact_radius, moments_about_centre_of_mass
    from tippe_bif.numerics.errors import NumericsError


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'tippe_bif' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


# No signal handler and no logging configuration at import: the long calls install the Ctrl-C handler for their
# own duration (tippe_bif.interrupt.honour_interrupts); the command line configures logging (-v).  The package
# logger gets only the NullHandler a library is expected to add (tippe_bif.logs).
logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [  # the same names as _EXPORTS (a literal list, for linters)
    "DEFAULT_WINDOW",
    "equilibrium_branches",
    "lambda_continuation",
    "nutation_boundaries",
    "organising_curves",
    "stability_chart",
    "StabilityChart",
    "CurveBranch",
    "CurvePoint",
    "Curve",
    "invert",
    "simulate",
    "simulate_newton_euler",
    "STATE_NAMES",
    "launch_state",
    "regular_precession_state",
    "vertical_thresholds",
    "VerticalThresholds",
    "AMPLITUDE_MEASURES",
    "averaged_rates",
    "AveragedRates",
    "FRICTION_LAWS",
    "MODEL_NAMES",
    "get_friction_law",
    "ParameterError",
    "NumericsError",
    "AnalysisError",
    "KeyedError",
    "TopParameters",
    "TOP_DEFAULTS",
    "takes_top",
    "PhysicalTop",
    "from_physical",
    "moments_about_centre_of_mass",
    "hertz_contact_radius",
    "boundary_topology",
    "boundary_transitions",
    "contact_resultants",
    "Outcome",
    "outcome",
    "predicted_final",
    "slide_stick_ratio",
    "stick_ratio",
    "continuation",
    "locus",
    "ParameterLocus",
    "classify",
    "Classification",
    "RefinedGrid",
    "refine_grid",
    "fine_classes",
    "OutcomeGrid",
    "outcome_grid",
    "CurveList",
    "write_explorer",
    "Phase",
    "simulate_stick_slip",
    "__version__",
]
