"""Defaults shared by every layer, the figures included (which may not import the physics): the (W, theta) window.

This module imports nothing, so the model, the analyses, the study schema and the plots all take the window from
here (re-exported as `tippe_bif.DEFAULT_WINDOW` and `tippe_bif.model.parameters.DEFAULT_WINDOW`).
"""

from __future__ import annotations

import math

# The rectangle (W_min, W_max, theta_min, theta_max) of the (W, theta) plane the analyses look at by default: W
# from -5 to 5, theta kept 0.05 off the vertical states, where the averaged variables are singular.
DEFAULT_WINDOW: tuple[float, float, float, float] = (-5.0, 5.0, 0.05, math.pi - 0.05)
