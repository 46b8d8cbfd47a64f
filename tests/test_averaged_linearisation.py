"""The averaged nutation growth rate at a rolling precession against the linearised full equations.

A rolling regular precession with V_G = 0 is an exact steady motion for viscous friction.  In the frame
turning with the line of nodes it is an equilibrium of (v_Gx, v_G*, Omega_x, Omega_y, Omega_z, theta); the
pair of eigenvalues near +-i omega0 belongs to the nutation, and its real part divided by eps tends, as
eps -> 0, to the growth rate (1/c) dc/dtau / eps of the averaged theory (every amplitude measure agrees
there because W and Theta do not drift; energy and action, quadratic in c, grow twice as fast).  Richardson extrapolation in eps removes the O(eps) term.
"""

import casadi as ca
import numpy as np
import pytest

from conftest import SEED_LAMBDAS
from tippe_bif.model.averaged import evaluate_field
from tippe_bif.model.equations import full_model

ALPHA, MU, RHO = 0.2, 2.25, 0.07


def corotating_jacobian(model):
    fm = full_model(model)
    y = ca.SX.sym("y", 6)
    p = ca.SX.sym("p", 5)
    x = ca.vertcat(y, 0, 0)  # psi = 0: space components equal the co-rotating ones
    xdot = fm.rhs(x, p, 0.0)
    psi_dot = xdot[6]
    ydot = ca.vertcat(xdot[0] + psi_dot * y[1], xdot[1] - psi_dot * y[0], xdot[2:6])
    return ca.Function("J", [y, p], [ca.jacobian(ydot, y)])


def nutation_real_part(J, state, lam, eps, omega0):
    """Real part of the oscillatory mode that lives in (Omega_x, theta) rather than in the velocity of G."""
    eig, vec = np.linalg.eig(np.array(J(state, [lam, ALPHA, MU, RHO, eps])))
    weight = (np.abs(vec[2]) + np.abs(vec[5])) / (np.abs(vec[0]) + np.abs(vec[1]) + 1e-300)
    candidates = [k for k in range(len(eig)) if abs(abs(eig[k].imag) - omega0) < 0.05]
    k = max(candidates, key=lambda i: weight[i])
    return eig[k].real


@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_growth_rate_equals_linearised_nutation_eigenvalue(lam):
    J = corotating_jacobian("viscous")
    thetas = np.linspace(0.3, np.pi - 0.3, 7)
    checked = 0
    for theta in thetas:
        denom = (1 - lam) * np.cos(theta) + lam * ALPHA
        if denom <= 0.05:
            continue
        for W in (1 / np.sqrt(denom), -1 / np.sqrt(denom)):
            ev = evaluate_field("viscous", W, theta, [lam, ALPHA, MU, RHO])
            omega0 = float(ev["omega0"])
            if abs(abs(W) - omega0) < 0.1:  # keep the turning V_G mode (frequency ~W) apart from the nutation
                continue
            state = [0, 0, 0, W * np.sin(theta), (W * np.cos(theta) - 1 / W) / lam, theta]
            eps = 1e-5
            r1 = nutation_real_part(J, state, lam, eps, omega0) / eps
            r2 = nutation_real_part(J, state, lam, 2 * eps, omega0) / (2 * eps)
            limit = 2 * r1 - r2
            for key in ("c_paper", "c_theta"):  # amplitudes
                assert float(ev[key]) == pytest.approx(limit, abs=1e-6)
            for key in ("c_energy", "c_action"):  # quadratic in the amplitude
                assert 0.5 * float(ev[key]) == pytest.approx(limit, abs=1e-6)
            checked += 1
    assert checked >= 6


@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_transverse_index_is_the_real_eigenvalue_of_the_full_linearisation(lam):
    """sigma, the transverse eigenvalue of the averaged flow across the rolling curve, is the real non-zero
    eigenvalue of the full equations at the rolling precession (divided by eps, eps -> 0)."""
    from tippe_bif.analysis.slow_functions import slow_functions

    J = corotating_jacobian("viscous")
    sf = slow_functions("viscous", lam=lam, alpha=ALPHA, mu=MU, rho=RHO)
    checked = 0
    for theta in np.linspace(0.3, np.pi - 0.3, 7):
        denom = (1 - lam) * np.cos(theta) + lam * ALPHA
        if denom <= 0.05:
            continue
        for W in (1 / np.sqrt(denom), -1 / np.sqrt(denom)):
            state = [0, 0, 0, W * np.sin(theta), (W * np.cos(theta) - 1 / W) / lam, theta]
            sigma = sf.value("sigma", [W, theta])
            reals = []
            for eps in (1e-5, 2e-5):
                eig = np.linalg.eigvals(np.array(J(state, [lam, ALPHA, MU, RHO, eps])))
                real = eig[np.abs(eig.imag) < 1e-9]
                reals.append(real[np.argmax(np.abs(real))].real / eps)  # the other real one is the family's 0
            assert 2 * reals[0] - reals[1] == pytest.approx(sigma, abs=1e-6)
            checked += 1
    assert checked >= 6
