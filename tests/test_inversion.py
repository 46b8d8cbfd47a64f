"""Full Newton-Euler simulations of a fast-spinning top started near upright: who turns over, and when."""

import numpy as np
import pytest
from scipy.optimize import brentq

from tippe_bif.analysis.inversion import invert

T_MAX = 1000.0  # ~ 50/eps; every run stops early once inverted


@pytest.mark.parametrize("model", ("viscous", "contensou"))
@pytest.mark.parametrize("lam", (0.9, 1.1))
def test_fast_top_inverts_inside_the_window(model, lam):
    r = invert(model, lam=lam, eps=0.05, t_max=T_MAX)
    assert r.stop_reason == "reached end"
    assert r.inverted, (r.final_theta, r.max_theta)
    assert 50 < r.time_to_invert < 500
    assert r.normal.min() > 0.5
    if model == "viscous":
        assert np.ptp(r.jellett) < 1e-6 * abs(r.jellett[0])  # Jellett's integral, no pivot torque
    assert np.all(np.diff(r.energy) <= 1e-9)  # friction only dissipates


@pytest.mark.parametrize("lam", (0.9, 1.1))
@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_dry_top_locks_into_rolling_and_stays_up(lam):
    # Coulomb friction (delta = 1e-6): the initial slip spin*sin(tilt) is killed in a few time units, before the
    # top has risen; a rolling top feels no friction work, and the instability of the upright state grows at
    # O(delta) only (see test_vertical_states), so it does not turn over.
    r = invert("dry", lam=lam, eps=0.05, t_max=T_MAX)
    assert not r.inverted and r.time_to_invert is None
    assert r.max_theta < 0.1
    assert np.max(r.slip[r.t > 50]) < 1e-5
    assert np.ptp(r.jellett) < 1e-5 * abs(r.jellett[0])  # stiff (1/delta) near rolling: integration error only


@pytest.mark.parametrize("lam", (0.9, 1.1))
def test_dry_top_inverts_when_the_regularisation_leaves_it_sliding(lam):
    r = invert("dry", lam=lam, eps=0.05, t_max=T_MAX, delta=1e-3)
    assert r.inverted, (r.final_theta, r.max_theta)
    assert 50 < r.time_to_invert < 500


@pytest.mark.parametrize("model", ("viscous", "dry", "contensou"))
@pytest.mark.parametrize("lam", (0.6, 1.5))
@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_top_outside_the_window_does_not_invert(model, lam):
    r = invert(model, lam=lam, eps=0.05, t_max=600.0)
    assert r.stop_reason == "reached end"
    assert not r.inverted
    assert r.max_theta < np.pi / 2


def test_lam_06_very_fast_top_rises_past_horizontal_to_the_rolling_precession():
    # lam = 0.6 < 1/(1+alpha): the rolling family runs from upright to cos Theta_max = -lam alpha/(1-lam) (107 deg);
    # with spin 10 Jellett's L puts the end state past pi/2 but far from pi.
    lam, alpha = 0.6, 0.2
    r = invert("viscous", lam=lam, spin=10.0, eps=0.05, t_max=600.0)
    assert not r.inverted and r.t_half is not None and r.time_to_invert is None  # past pi/2, not over

    def family_L(th):
        W = 1 / np.sqrt((1 - lam) * np.cos(th) + lam * alpha)
        return W * (1 - alpha * np.cos(th)) + (alpha - np.cos(th)) / W

    theta_max = np.arccos(-lam * alpha / (1 - lam))
    theta_end = brentq(lambda th: family_L(th) - r.jellett[0], 1e-6, theta_max - 1e-9)
    assert np.pi / 2 < theta_end < 2.0
    assert r.final_theta == pytest.approx(theta_end, abs=0.02)
