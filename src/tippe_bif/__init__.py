"""tippe_bif: averaged dynamics, continuation and bifurcation diagrams of the tippe top.

Layers, importing downward only:
  model/         parameters, friction laws, full equations, evolutionary variables, averaged fields (CasADi, no I/O)
  continuation/  a continuation core that knows nothing of tops
  analysis/      the top's curves and simulations, built from the two above
  plots, study/, cli   figures, study files, data files, the command line

Public API (numpy in, numpy out):
  averaged_rates, equilibrium_branches, nutation_boundaries, organising_curves, lambda_continuation,
  stability_chart, vertical_thresholds, simulate, invert
"""

from tippe_bif.analysis.curves import (
    DEFAULT_WINDOW,
    equilibrium_branches,
    lambda_continuation,
    nutation_boundaries,
    organising_curves,
    stability_chart,
)
from tippe_bif.analysis.inversion import invert
from tippe_bif.analysis.outcome import Outcome, outcome, predicted_final
from tippe_bif.analysis.simulation import simulate, simulate_newton_euler
from tippe_bif.analysis.sticking import slide_stick_ratio, stick_ratio
from tippe_bif.analysis.vertical import vertical_thresholds
from tippe_bif.interrupt import install_if_default
from tippe_bif.model.averaged import AMPLITUDE_MEASURES, averaged_rates
from tippe_bif.model.equations import STATE_NAMES, launch_state, regular_precession_state
from tippe_bif.model.friction import FRICTION_LAWS, MODEL_NAMES, get_friction_law
from tippe_bif.model.parameters import ParameterError, TopParameters
from tippe_bif.model.physical import PhysicalTop, from_physical, moments_about_centre_of_mass

__version__ = "0.1.0"

install_if_default()  # Ctrl-C stops long computations even inside CasADi calls (tippe_bif.interrupt)

__all__ = [
    "ParameterError",
    "PhysicalTop",
    "from_physical",
    "moments_about_centre_of_mass",
    "TopParameters",
    "FRICTION_LAWS",
    "MODEL_NAMES",
    "AMPLITUDE_MEASURES",
    "get_friction_law",
    "averaged_rates",
    "equilibrium_branches",
    "nutation_boundaries",
    "organising_curves",
    "lambda_continuation",
    "stability_chart",
    "vertical_thresholds",
    "simulate",
    "simulate_newton_euler",
    "STATE_NAMES",
    "launch_state",
    "regular_precession_state",
    "invert",
    "outcome",
    "Outcome",
    "predicted_final",
    "stick_ratio",
    "slide_stick_ratio",
    "DEFAULT_WINDOW",
    "__version__",
]
