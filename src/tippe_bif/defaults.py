"""Defaults shared by every layer, the figures included (which may not import the physics): the seed's example top
and the (W, theta) window.

This module imports nothing, so the model, the analyses, the study schema and the plots all take these from here:
the window is re-exported as `tippe_bif.DEFAULT_WINDOW` and `tippe_bif.model.parameters.DEFAULT_WINDOW`; the top's
defaults are TopParameters' field defaults (and so `TOP_DEFAULTS` and every `takes_top` function's), the study
file's `top` section's and those of the few internal helpers that take the top as loose keywords.
"""

from __future__ import annotations

import math

# The rectangle (W_min, W_max, theta_min, theta_max) of the (W, theta) plane the analyses look at by default: W
# from -5 to 5, theta kept 0.05 off the vertical states, where the averaged variables are singular.
DEFAULT_WINDOW: tuple[float, float, float, float] = (-5.0, 5.0, 0.05, math.pi - 0.05)

# The seed's example top (Sidorenko & Skorokhod): alpha = a/R, mu = m R^2/A, rho = sigma/R and the friction constant
# eps.  lam = C/A has no default: it is the parameter every study varies.
SEED_TOP: dict[str, float] = {"alpha": 0.2, "mu": 2.25, "rho": 0.07, "eps": 0.05}
