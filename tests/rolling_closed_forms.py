"""Closed forms of the rolling family, derived in docs/theory.md ("The top across parameter space"), as test oracles.

On the family W^2 = 1/d, d = (1 - lam) x + lam alpha, x = cos Theta, the Jellett constant is
L = W (1 - alpha x) - (x - alpha)/W; at the vertical states L_upright = lam (1 - alpha)^2 / sqrt(1 - lam (1 - alpha))
and L_inverted = lam (1 + alpha)^2 / sqrt(lam (1 + alpha) - 1); the fold of the family at fixed lam (dL/dx = 0 along
it) has d_f = sqrt((lam (1 - alpha^2) - 1)/3) and x_f = (lam alpha - d_f)/(lam - 1).  Nothing here is imported
from tippe_bif.
"""

import numpy as np


def L_upright(lam, alpha):
    return lam * (1 - alpha) ** 2 / np.sqrt(1 - lam * (1 - alpha))


def L_inverted(lam, alpha):
    return lam * (1 + alpha) ** 2 / np.sqrt(lam * (1 + alpha) - 1)


def closed_fold(lam, alpha):
    d = np.sqrt((lam * (1 - alpha**2) - 1) / 3)
    x = (lam * alpha - d) / (lam - 1)
    W = 1 / np.sqrt(d)
    return W, np.arccos(np.clip(x, -1, 1)), W * (1 - alpha * x) - (x - alpha) / W


def on_family(W, theta, lam, alpha):
    """(|W^2 d - 1|, L) of points claimed to be rolling precessions: residuals of the closed form."""
    x = np.cos(theta)
    d = (1 - lam) * x + lam * alpha
    return np.abs(W**2 * d - 1), W * (1 - alpha * x) - (x - alpha) / W


def lp_bp_upright(lam, alpha):
    """Zero where the fold is born at upright spinning: 4 (1 - lam (1 - alpha))^2 = lam (lam - 1) (1 - alpha)^2."""
    return 4 * (1 - lam * (1 - alpha)) ** 2 - lam * (lam - 1) * (1 - alpha) ** 2


def lp_bp_inverted(lam, alpha):
    """Zero where the fold meets inverted spinning: 3 (lam (1 + alpha) - 1)^2 = lam (1 - alpha^2) - 1."""
    return 3 * (lam * (1 + alpha) - 1) ** 2 - (lam * (1 - alpha**2) - 1)
