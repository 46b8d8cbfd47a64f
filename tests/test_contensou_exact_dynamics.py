"""The exact Contensou law in the top's dynamics: averaged rates against full simulations, and the vertical states.

The averaged rates of "contensou_exact" are measured in full simulations at small eps with the machinery of
tests/test_averaged_vs_full.py, on both sides of the disc's rim s = |U| / (rho |Omega0r|) = 1 and on the no-slip
curve itself (U = 0), where the exact law -- unlike the Pade one -- is smooth, so the first-order theory holds there.
The amplitude is smaller than in that file: near the no-slip curve the law acts like a viscous one of coefficient
3 pi / (8 rho |w|) ~ 20, and the O(c^2) correction to the drift grows with it (measured: ~2000 c^2 relative at
lam = 1.1, W = 1.8, Theta = 2.9, where the drift rate is small); with c = 0.00125 it stays below 0.3 %.
"""

import numpy as np
import pytest

from conftest import SEED_LAMBDAS
from test_averaged_vs_full import CANDIDATES, close, run_and_measure
from tippe_bif.analysis.vertical import vertical_thresholds
from tippe_bif.model.averaged import evaluate_field

MODEL = "contensou_exact"
ALPHA, MU, RHO = 0.2, 2.25, 0.07
SMALL_AMPLITUDE = 0.00125
KEYS = ("W", "theta", "c_paper", "c_theta", "c_energy", "c_action")


def slip_ratio(ev):
    return abs(float(ev["U"])) / (RHO * abs(float(ev["spin_r"])))


def points_for(lam):
    """Two precessions on the no-slip curve, two with the instantaneous centre inside the disc, two outside."""
    no_slip = []
    for theta, sign in ((0.7, 1.0), (1.3, -1.0), (2.0, 1.0), (1.0, -1.0)):
        d = (1 - lam) * np.cos(theta) + lam * ALPHA
        if d > 0:
            no_slip.append((sign / np.sqrt(d), theta))  # U = 0: W^2 ((1 - lam) cos Theta + lam alpha) = 1
    inside, outside = [], []
    for W, th in CANDIDATES:
        s = slip_ratio(evaluate_field(MODEL, W, th, [lam, ALPHA, MU, RHO]))
        (inside if s < 0.8 else outside if s > 1.25 else []).append((W, th))
    return no_slip[:2] + inside[:2] + outside[:2]


@pytest.mark.slow
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_exact_contensou_rates_match_full_simulation(lam):
    points = points_for(lam)
    ratios = [slip_ratio(evaluate_field(MODEL, W, th, [lam, ALPHA, MU, RHO])) for W, th in points]
    assert len(points) >= 4 and min(ratios) < 1e-9 and max(ratios) > 1.25  # 22 points over the four lam
    assert min(W for W, _ in points) < 0 < max(W for W, _ in points)
    failures = []
    for W, th in points:
        ev = evaluate_field(MODEL, W, th, [lam, ALPHA, MU, RHO])
        assert all(np.isfinite(float(ev[k])) for k in KEYS)  # the theory is defined on U = 0 for this law
        got = run_and_measure(MODEL, lam, W, th, ev, amplitude=SMALL_AMPLITUDE)
        failures += [(W, th, k, got[k], float(ev[k])) for k in KEYS if not close(got[k], float(ev[k]))]
    assert not failures, failures


@pytest.mark.parametrize("lam", [0.9, 1.1])
def test_vertical_thresholds_equal_the_pade_ones(lam):
    """At a vertical spin the slip is zero; both laws have force slope 3pi/(8 rho |n|) and torque 3 pi rho/16 there, and
    no first-order dependence of the torque on the slip (Pade: |v| regularised; exact: v^2), so the linearisations and
    hence the thresholds coincide, up to the regularisation delta, which enters the Pade force at first order."""
    delta = 1e-10
    exact = vertical_thresholds(MODEL, lam=lam, delta=delta)
    pade = vertical_thresholds("contensou", lam=lam, delta=delta)
    for state in ("upright", "inverted"):
        assert exact[state] is not None and abs(exact[state] - pade[state]) <= 1e-8 * pade[state]
