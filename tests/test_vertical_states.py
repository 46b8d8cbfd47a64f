"""Linear stability of the vertical spinning states: thresholds vs the rolling family (Jellett's argument)."""

import numpy as np
import pytest

from conftest import MODELS, SEED_LAMBDAS
from tippe_bif.analysis.vertical import (
    N_TILT,
    growth_rate,
    growth_rates,
    linearisation,
    rolling_family_vertical_spins,
    tilt_eigenvalues,
    vertical_thresholds,
)

ALPHA = 0.2
SMOOTH_AT_THRESHOLD = ("viscous", "dry")  # no pivot torque: Jellett's L survives


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_spin_is_decoupled_and_vertical_state_is_steady(model, lam):
    _j6, j7, f7 = linearisation(model, 2.0, lam=lam)
    assert np.abs(j7[:N_TILT, N_TILT]).max() < 1e-12 and np.abs(j7[N_TILT, :N_TILT]).max() < 1e-12
    assert np.abs(f7[:N_TILT]).max() < 1e-14
    if model == "contensou":
        assert f7[N_TILT] < 0  # the pivot torque slows the spin: frozen in the linearisation
    else:
        assert f7[N_TILT] == 0


@pytest.mark.parametrize("model", SMOOTH_AT_THRESHOLD)
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_thresholds_are_where_the_rolling_family_meets_the_vertical(model, lam):
    th = vertical_thresholds(model, lam=lam, alpha=ALPHA)
    closed = rolling_family_vertical_spins(lam, ALPHA)
    assert (th["upright"] is None) == (lam >= 1 / (1 - ALPHA))
    assert (th["inverted"] is None) == (lam <= 1 / (1 + ALPHA))
    for state in ("upright", "inverted"):
        if closed[state] is None:
            assert th[state] is None
            continue
        n_star, w_star = closed[state]
        assert th[state] == pytest.approx(n_star, abs=1e-8)
        # Jellett: at threshold the linearisation carries the rolling precession +-i W with zero real part
        ev = tilt_eigenvalues(
            model, th[state], state=state, lam=lam, alpha=ALPHA, delta=1e-3 if model == "dry" else 1e-6
        )
        k = np.argmin(np.abs(np.abs(ev.imag) - w_star) + np.abs(ev.real))
        assert abs(ev[k].real) < 1e-10
        assert abs(ev[k].imag) == pytest.approx(w_star, rel=1e-9)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("lam", (0.6, 0.9, 1.1))
def test_fast_upright_spinning_is_unstable_slow_is_stable(model, lam):
    n = vertical_thresholds(model, lam=lam)["upright"]
    assert growth_rate(model, n * (1 - 1e-3), state="upright", lam=lam) < 0
    assert growth_rate(model, n * (1 + 1e-3), state="upright", lam=lam) > 0
    assert growth_rate(model, 5 * n, state="upright", lam=lam) > 0


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("lam", (0.9, 1.1, 1.5))
def test_fast_inverted_spinning_is_stable_slow_is_unstable(model, lam):
    n = vertical_thresholds(model, lam=lam)["inverted"]
    assert growth_rate(model, n * (1 - 1e-3), state="inverted", lam=lam) > 0
    assert growth_rate(model, n * (1 + 1e-3), state="inverted", lam=lam) < 0
    assert growth_rate(model, 5 * n, state="inverted", lam=lam) < 0


@pytest.mark.parametrize("model", MODELS)
def test_outside_the_window_the_vertical_state_keeps_its_stability(model):
    # lam = 1.5 >= 1/(1-alpha): upright stable at every spin; lam = 0.6 <= 1/(1+alpha): inverted never stable
    for n in (0.5, 2.0, 10.0, 50.0):
        assert growth_rate(model, n, state="upright", lam=1.5) < 0
        assert growth_rate(model, n, state="inverted", lam=0.6) > 0


@pytest.mark.parametrize("lam", (0.9, 1.1))
def test_dry_threshold_does_not_depend_on_the_regularisation(lam):
    ref = rolling_family_vertical_spins(lam, ALPHA)
    for delta in (1e-3, 1e-4, 1e-6):
        th = vertical_thresholds("dry", lam=lam, delta=delta)
        assert th["upright"] == pytest.approx(ref["upright"][0], abs=1e-8)
        assert th["inverted"] == pytest.approx(ref["inverted"][0], abs=1e-8)


def test_dry_growth_rate_vanishes_with_the_regularisation():
    # near zero slip the regularised dry law is viscous with coefficient 1/delta: the slow (rolling) modes
    # are damped or driven at O(delta), so the delta -> 0 limit of the instability has zero growth rate
    rates = [growth_rate("dry", 9.0, lam=0.9, delta=d) for d in (1e-3, 1e-4, 1e-5)]
    assert rates[0] > 0
    assert rates[0] / rates[1] == pytest.approx(10, rel=0.05)
    assert rates[1] / rates[2] == pytest.approx(10, rel=0.05)


@pytest.mark.parametrize("lam", (0.9, 1.1))
def test_viscous_thresholds_do_not_depend_on_eps(lam):
    ref = vertical_thresholds("viscous", lam=lam, eps=0.05)
    for eps in (0.01, 0.2, 1.0):
        th = vertical_thresholds("viscous", lam=lam, eps=eps)
        assert th["upright"] == pytest.approx(ref["upright"], abs=1e-10)
        assert th["inverted"] == pytest.approx(ref["inverted"], abs=1e-10)


@pytest.mark.parametrize("lam", (0.9, 1.1))
def test_contensou_frozen_spin_thresholds_are_an_eps_correction_of_the_viscous_ones(lam):
    ref = rolling_family_vertical_spins(lam, ALPHA)
    shifts = []
    for eps in (0.01, 0.05):
        th = vertical_thresholds("contensou", lam=lam, eps=eps)
        shifts.append(abs(th["upright"] - ref["upright"][0]) + abs(th["inverted"] - ref["inverted"][0]))
    assert 0 < shifts[0] < shifts[1] < 0.02


@pytest.mark.parametrize("model", ["viscous", "dry"])
def test_threshold_on_a_scan_point_is_still_found(model):
    """At lam = 1.17 the upright threshold (1 - alpha)/sqrt(1 - lam + lam alpha) = sqrt(10) is a scan point."""
    lam, a = 1.17, 0.2
    got = vertical_thresholds(model, lam=lam)
    assert got["upright"] == pytest.approx((1 - a) / np.sqrt(1 - lam + lam * a), abs=1e-9)
    assert got["inverted"] == pytest.approx((1 + a) / np.sqrt(lam * (1 + a) - 1), abs=1e-9)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("state", ("upright", "inverted"))
def test_scan_in_one_mapped_call_equals_the_pointwise_growth_rate(model, state):
    spins = np.geomspace(0.05, 60.0, 37)
    delta = 1e-3 if model == "dry" else 1e-6
    one_by_one = np.array([growth_rate(model, n, state=state, lam=1.1, delta=delta) for n in spins])
    assert np.abs(growth_rates(model, spins, state=state, lam=1.1, delta=delta) - one_by_one).max() < 1e-14
