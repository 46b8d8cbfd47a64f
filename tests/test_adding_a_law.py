"""The worked example of docs/adding-a-friction-law.md, run as written: a new law is one entry in FRICTION_LAWS.

The example law is viscous slip friction plus a viscous pivot torque m_r = -kappa rho^2 omega_Z (a lubricated
contact).  Its averaged Jellett rate at a regular precession has a closed form from the pivot-torque balance
dL/dtau = (eps/alpha) N m_r (1 - alpha cos Theta) with N = 1 and omega_Z the precession's vertical spin, which
the package must reproduce through its generic averaging without knowing anything about the new law.
"""

from __future__ import annotations

import math

import pytest

import tippe_bif as tb
from tippe_bif.model import friction

KAPPA = 2.0


def _viscous_pivot(slip_x, slip_y, spin, rho, delta):
    """Viscous slip friction and a viscous pivot torque, per unit normal force."""
    return -slip_x, -slip_y, -KAPPA * rho**2 * spin


@pytest.fixture
def with_new_law(monkeypatch):
    law = friction.FrictionLaw("viscous_pivot", "viscous with pivot torque", _viscous_pivot, has_pivot_torque=True)
    monkeypatch.setitem(friction.FRICTION_LAWS, "viscous_pivot", law)
    return law


@pytest.mark.parametrize(("lam", "W", "theta"), [(0.9, 1.5, 1.0), (1.1, -2.0, 2.2), (1.5, 2.5, 0.6)])
def test_new_law_goes_through_the_generic_averaging(with_new_law, lam, W, theta):
    alpha, rho = 0.2, 0.07
    r = tb.averaged_rates("viscous_pivot", W, theta, lam=lam, alpha=alpha, rho=rho)
    omega_z = W * math.sin(theta) ** 2 + (W * math.cos(theta) - 1 / W) * math.cos(theta) / lam
    expected = (1 / alpha) * (-KAPPA * rho**2 * omega_z) * (1 - alpha * math.cos(theta))
    assert float(r["L_rate"]) == pytest.approx(expected, rel=1e-9)
    viscous = tb.averaged_rates("viscous", W, theta, lam=lam, alpha=alpha, rho=rho)
    assert float(viscous["L_rate"]) == pytest.approx(0.0, abs=1e-12)  # without the pivot torque L is kept
