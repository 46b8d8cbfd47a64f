"""The public API agrees with the study files: the same inputs are accepted, the same outputs produced."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tippe_bif as tb


@pytest.mark.parametrize("bad", ["1.1", b"1.1", True])
def test_numbers_are_not_parsed_from_text_in_the_api_either(bad):
    with pytest.raises(tb.ParameterError, match=r"lam must be a number in \(0, 2\]"):
        tb.averaged_rates("viscous", 1.5, 1.0, lam=bad)
    with pytest.raises(tb.ParameterError, match="alpha must be a number"):
        tb.TopParameters(1.1, alpha="0.2")


def test_stability_chart_of_a_law_with_pivot_torque_is_empty_not_an_error():
    loci, points = tb.stability_chart("contensou", lam_range=(0.8, 1.2))
    assert loci == [] and points == []
    with pytest.raises(ValueError, match="lam_range"):
        tb.stability_chart("contensou", lam_range=(1.2, 0.8))


def test_launch_state_is_a_spin_about_the_symmetry_axis_with_the_centre_of_mass_at_rest():
    # Independent check through Jellett's integral, seed l = R A omega_y sin(theta) + (R cos(theta) - a) C omega_z:
    # with omega = n e_zeta (omega_y = 0) and in the units A R sqrt(m g a / A), L = lam n (cos(tilt) - alpha).
    from tippe_bif.model.equations import full_model

    lam, alpha, n, tilt = 1.1, 0.2, 7.0, 0.3
    p = tb.TopParameters(lam, alpha=alpha)
    x = tb.launch_state(n, tilt)
    _E, _u, _upsilon, L = (float(v) for v in full_model("viscous").invariants(x, p.vector()))
    assert L == pytest.approx(lam * n * (math.cos(tilt) - alpha), rel=1e-12)
    traj = tb.simulate("viscous", x, p.with_(eps=0.0), np.linspace(0, 2, 5))
    assert np.ptp(traj.energy) < 1e-9 and np.ptp(traj.jellett) < 1e-9  # a frictionless launch conserves both
