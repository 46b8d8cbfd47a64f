"""tippe_bif: averaged dynamics, continuation and bifurcation diagrams of the tippe top.

Layers, importing downward only:
  model/         parameters, friction laws, full equations, evolutionary variables, averaged fields (CasADi, no I/O)
  continuation/  a continuation core that knows nothing of tops
  analysis/      the top's curves and simulations, built from the two above
  study/, cli    study files, data files, figures, the command line
"""
from tippe_bif.model.parameters import ParameterError, TopParameters
from tippe_bif.model.friction import FRICTION_LAWS, MODEL_NAMES, get_friction_law

__version__ = "0.1.0"

__all__ = ["ParameterError", "TopParameters", "FRICTION_LAWS", "MODEL_NAMES", "get_friction_law", "__version__"]
