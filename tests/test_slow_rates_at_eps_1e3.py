"""At eps = 1e-3 (issue: validation against the full dynamics) the full simulation's slow drift of (W, Theta)
and the growth of the nutation agree with the averaged rates to a few per cent, for each friction law at
the seed's lam.  Unlike tests/test_averaged_vs_full.py, eps is fixed here, so the test uses points where
W and Theta move by at most 0.08 over the 10 nutation periods of the fit: where the slow rates times
the nutation period are large, 10 periods at eps = 1e-3 are no longer "slow" and no fit of a rate applies."""

import numpy as np
import pytest

from conftest import MODELS, SEED_LAMBDAS
from test_averaged_vs_full import theory_applies
from tippe_bif.analysis.projection import measured_slow_rates
from tippe_bif.analysis.simulation import simulate
from tippe_bif.model.averaged import evaluate_field
from tippe_bif.model.equations import regular_precession_state
from tippe_bif.model.parameters import TopParameters

CANDIDATES = [(s * W, th) for W in (0.8, 1.5, 2.2, 3.0) for s in (1, -1) for th in (0.3, 0.8, 1.3, 1.8, 2.3, 2.8)]


def sample_points(model, lam):
    """Candidates where the first-order theory applies (slip, vertical spin away from zero) and slow enough."""
    out = []
    for W, th in CANDIDATES:
        ev = evaluate_field(model, W, th, [lam, 0.2, 2.25, 0.07])
        if theory_applies(model, ev) and slow_enough(ev):
            out.append((W, th))
    return out


EPS = 1e-3
PERIODS = 10
# Two runs per point: the drift of (W, Theta) carries an O(c^2) correction, so it is read at c = 0.005; the
# growth of c is read at c = 0.04, because friction at eps = 1e-3 also forces a nutation of its own, of energy
# O(eps^2), which the first-order rate, O(eps c^2), must dominate.
RUNS = ((0.005, ("W", "theta")), (0.04, ("c_paper", "c_theta")))
MAX_EXCURSION = 0.08


def slow_enough(ev):
    period = 2 * np.pi / float(ev["omega0"])
    speed = abs(float(ev["W"])) + abs(float(ev["theta"]))  # ln h is fitted as it decays: only (W, Theta) count
    return EPS * PERIODS * period * speed <= MAX_EXCURSION


@pytest.mark.parametrize("lam", SEED_LAMBDAS)
@pytest.mark.parametrize("model", MODELS)
def test_slow_rates_at_eps_1e3(model, lam):
    failures = []
    points = sample_points(model, lam)
    points = points[:: max(1, len(points) // 3)][:3]  # spread over the candidates
    assert len(points) >= 2
    for W, th in points:
        ev = evaluate_field(model, W, th, [lam, 0.2, 2.25, 0.07])
        omega0 = float(ev["omega0"])
        period = 2 * np.pi / omega0
        for amplitude, keys in RUNS:
            x0 = regular_precession_state(W, th, lam, omega_x=amplitude * omega0)
            traj = simulate(
                model,
                x0,
                TopParameters(lam, eps=EPS),
                np.arange(0.0, PERIODS * period, period / 40),
                rtol=1e-11,
                atol=1e-13,
            )
            assert traj.stop_reason == "reached end"
            got = measured_slow_rates(traj, W, EPS)
            for key in keys:
                want = float(ev[key])
                if abs(got[key] - want) > max(0.05 * abs(want), 5e-3):
                    failures.append((W, th, key, got[key], want))
    assert not failures, failures
