"""The averaged fields against full simulations at small eps (issue: averaged vector fields).

For each friction law and each of the seed's lam, eight reference precessions spread over the (W, Theta)
plane (both signs of W, Theta from 0.2 to pi - 0.2) are given a small nutation; the full equations are
integrated at eps <= 1e-4 and the slow drift of (W, Theta) and the growth of every amplitude measure are
measured once per nutation period.  They must agree with the first-order averaged rates to 1 % (or 1e-3
absolute for rates near zero).

eps is chosen per point so that over the fit the slow variables move by a set excursion (where the slow
rates are large, eps is below 1e-4): the measured rate is the start-point slope of a quadratic fit through
once-per-period samples taken at the same nutation phase, and a larger excursion would make the fit, not
the theory, the limit of the comparison.
"""

import numpy as np
import pytest

from conftest import MODELS, SEED_LAMBDAS
from tippe_bif.analysis.projection import measured_slow_rates
from tippe_bif.analysis.simulation import simulate
from tippe_bif.model.averaged import evaluate_field
from tippe_bif.model.equations import regular_precession_state
from tippe_bif.model.parameters import TopParameters

AMPLITUDE = 0.005  # the O(c^2) corrections of the drift stay below 0.1 %
MAX_EPS = 1e-4
EXCURSION = 0.003  # how far (W, Theta, ln h) move over the fit
PERIODS = 40
CANDIDATES = [
    (-2.5, 0.3),
    (-1.5, 1.2),
    (-1.0, 2.4),
    (-2.0, 2.8),
    (0.8, 0.6),
    (1.4, 1.6),
    (2.2, 2.2),
    (3.0, 0.9),
    (1.8, 2.9),
    (-0.7, 0.25),
    (2.6, 1.3),
    (-3.0, 1.8),
    (1.1, 2.6),
    (-2.2, 1.0),
    (0.5, 1.9),
    (-1.2, 0.7),
    (2.8, 2.5),
    (-2.8, 2.2),
]


def theory_applies(model, ev):
    """The slip oscillates with the nutation; a kinked law needs it small against |U| (and |Omega0r|)."""
    if model != "viscous" and abs(float(ev["U"])) < 0.2:
        return False
    return not (model == "contensou" and abs(float(ev["spin_r"])) < 0.2)


def sample_points(model, lam):
    """Eight candidates on which the first-order theory applies (slip and vertical spin not near zero)."""
    chosen = [
        (W, th) for W, th in CANDIDATES if theory_applies(model, evaluate_field(model, W, th, [lam, 0.2, 2.25, 0.07]))
    ]
    return chosen[:8]


def close(measured, predicted):
    return abs(measured - predicted) <= max(0.01 * abs(predicted), 1e-3)


@pytest.mark.parametrize("lam", SEED_LAMBDAS)
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_averaged_rates_match_full_simulation(model, lam):
    points = sample_points(model, lam)
    assert len(points) == 8
    assert min(W for W, _ in points) < 0 < max(W for W, _ in points)
    failures = []
    for W, th in points:
        ev = evaluate_field(model, W, th, [lam, 0.2, 2.25, 0.07])
        got = run_and_measure(model, lam, W, th, ev)
        keys = ("W", "theta", "c_paper", "c_theta", "c_energy", "c_action")
        failures += [(W, th, k, got[k], float(ev[k])) for k in keys if not close(got[k], float(ev[k]))]
    assert not failures, failures


def run_and_measure(model, lam, W, th, ev, amplitude=AMPLITUDE):
    omega0 = float(ev["omega0"])
    period = 2 * np.pi / omega0
    duration = PERIODS * period
    speed = abs(float(ev["W"])) + abs(float(ev["theta"])) + abs(float(ev["c_energy"]))
    eps = min(MAX_EPS, EXCURSION / (duration * speed))
    x0 = regular_precession_state(W, th, lam, omega_x=amplitude * omega0)
    traj = simulate(
        model, x0, TopParameters(lam, eps=eps), np.arange(0.0, duration, period / 60), rtol=1e-12, atol=1e-14
    )
    assert traj.stop_reason == "reached end"
    return measured_slow_rates(traj, W, eps)
