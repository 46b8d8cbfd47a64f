"""Properties of the averaged fields that come from outside the code: Jellett's integral, the rolling
precessions, the pivot-torque balance, the seed's closed forms (with our corrections), the linearisation
of the full equations, and the frequency of small nutations."""

import casadi as ca
import numpy as np
import pytest

from conftest import MODELS, SEED_LAMBDAS
from tippe_bif.model.averaged import averaged_rates, evaluate_field
from tippe_bif.model.evolutionary import precession_from_momenta, precession_quantities, top_symbols
from tippe_bif.model.seed_formulas import seed_closed_forms

ALPHA, MU, RHO = 0.2, 2.25, 0.07


def grid(n=25):
    W = np.concatenate([np.linspace(-3, -0.3, n), np.linspace(0.3, 3, n)])
    T = np.linspace(0.2, np.pi - 0.2, n)
    return np.meshgrid(W, T)


@pytest.mark.parametrize("model", ["viscous", "dry"])
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_averaged_flow_conserves_jellett(model, lam):
    W, T = grid()
    r = averaged_rates(model, W, T, lam=lam)
    Ws, Ts, p = top_symbols()
    L = precession_quantities(Ws, Ts, p).jellett
    gradL = ca.Function("gL", [Ws, Ts, p], [ca.gradient(L, Ws), ca.gradient(L, Ts)])
    gW, gT = (
        np.array(v).reshape(W.shape) for v in gradL.map(W.size)(W.ravel()[None], T.ravel()[None], [lam, ALPHA, MU, RHO])
    )
    flux = gW * r["W"] + gT * r["theta"]
    ok = np.isfinite(flux)
    assert ok.mean() > 0.95
    assert np.max(np.abs(flux[ok])) < 1e-12 * max(1.0, np.max(np.abs(r["W"][ok])))


@pytest.mark.parametrize("model", ["viscous", "dry"])
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_rolling_precessions_are_equilibria(model, lam):
    T = np.linspace(0.2, np.pi - 0.2, 50)
    denom = (1 - lam) * np.cos(T) + lam * ALPHA
    T = T[denom > 0.02]
    W = 1 / np.sqrt((1 - lam) * np.cos(T) + lam * ALPHA)
    for sign in (1, -1):
        res = evaluate_field("viscous", sign * W, T, [lam, ALPHA, MU, RHO])
        assert np.max(np.abs(res["U"])) < 1e-12
        assert np.max(np.abs(res["W"])) < 1e-12 and np.max(np.abs(res["theta"])) < 1e-12
    if model == "dry":  # the dry law is not differentiable there: the theory must say so
        assert np.all(np.isnan(averaged_rates("dry", W, T, lam=lam)["W"]))


@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_contensou_jellett_rate_is_the_pivot_torque_balance(lam):
    """dL/dtau = -(1 - alpha cos Theta) Pi0r Omega0r / alpha, Pi0r = rho^2/(5|U| + 16 rho |Omega0r| / 3pi)."""
    W, T = grid()
    r = evaluate_field("contensou", W, T, [lam, ALPHA, MU, RHO])
    U, spin = r["U"], r["spin_r"]
    pivot = RHO**2 / (5 * np.abs(U) + 16 * RHO * np.abs(spin) / (3 * np.pi))
    expected = -(1 - ALPHA * np.cos(T)) * pivot * spin / ALPHA
    assert np.allclose(r["L_rate"], expected, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("model", ["viscous", "dry"])
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_seed_closed_forms_agree_with_the_general_derivation(model, lam):
    Ws, Ts, p = top_symbols()
    seed = seed_closed_forms(model, Ws, Ts, p)
    fn = ca.Function("seed", [Ws, Ts, p], [seed["W"], seed["theta"], seed["c_paper"]])
    W, T = grid()
    sW, sT, sc = (
        np.array(v).reshape(W.shape) for v in fn.map(W.size)(W.ravel()[None], T.ravel()[None], [lam, ALPHA, MU, RHO])
    )
    ours = evaluate_field(model, W, T, [lam, ALPHA, MU, RHO])
    for a, b in ((sW, ours["W"]), (sT, ours["theta"]), (sc, ours["c_paper"])):
        ok = np.isfinite(b)
        assert ok.mean() > 0.95
        assert np.allclose(a[ok], b[ok], rtol=1e-8, atol=1e-10)


def test_nutation_frequency_is_the_seeds_omega0():
    """omega0^2 = (W^4 + 2 W^2 cos Theta + 1) / (W^2 (1 + mu alpha^2 sin^2 Theta)) from V''/m by AD."""
    W, T = grid()
    r = evaluate_field("viscous", W, T, [0.9, ALPHA, MU, RHO])
    closed = np.sqrt((W**4 + 2 * W**2 * np.cos(T) + 1) / (W**2 * (1 + MU * ALPHA**2 * np.sin(T) ** 2)))
    assert np.allclose(r["omega0"], closed, rtol=1e-12)


def test_determinant_has_sin_squared():
    W, T = grid()
    r = evaluate_field("viscous", W, T, [1.1, ALPHA, MU, RHO])
    w2 = (W**4 + 2 * W**2 * np.cos(T) + 1) / (W**2 * (1 + MU * ALPHA**2 * np.sin(T) ** 2))
    assert np.allclose(r["D"], w2 * np.sin(T) * (1 + MU * ALPHA**2 * np.sin(T) ** 2) / W, rtol=1e-12)


def test_inverse_map_recovers_the_precession(rng):
    for _ in range(50):
        W, T = rng.choice([-1, 1]) * rng.uniform(0.2, 3), rng.uniform(0.1, 3.0)
        u, ups = W * np.cos(T) - 1 / W, W - np.cos(T) / W
        W2, T2 = precession_from_momenta(u, ups, W_guess=W)
        assert W2 == pytest.approx(W, abs=1e-10) and T2 == pytest.approx(T, abs=1e-9)


@pytest.mark.parametrize("model", MODELS)
def test_undefined_points_are_nan_not_numbers(model):
    r = averaged_rates(model, [0.0, 1.0, 1.0], [1.0, 0.0, np.pi], lam=0.9)
    for key in ("W", "theta", "c"):
        assert np.all(np.isnan(r[key]))


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="lam"):
        averaged_rates("viscous", 1.0, 1.0, lam=-1)
    with pytest.raises(ValueError, match="amplitude"):
        averaged_rates("viscous", 1.0, 1.0, lam=1, amplitude="bogus")
    with pytest.raises(ValueError, match="law must be one of"):
        averaged_rates("sticky", 1.0, 1.0, lam=1)


@pytest.mark.parametrize("model", ["contensou", "contensou_exact"])
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_contensou_has_no_interior_equilibria(lam, model):
    """dW = dTheta = 0 would need U = 0 and Omega0r = 0 together; on U = 0, Omega0r = W (1 - alpha cos Theta) != 0.

    So along the no-slip curve the pivot torque keeps changing L, and off it the flow never stops either.
    """
    T = np.linspace(0.2, np.pi - 0.2, 200)
    denom = (1 - lam) * np.cos(T) + lam * ALPHA
    T = T[denom > 0.01]
    W = 1 / np.sqrt((1 - lam) * np.cos(T) + lam * ALPHA)  # U = 0
    r = evaluate_field(model, W, T, [lam, ALPHA, MU, RHO])
    assert np.allclose(r["spin_r"], W * (1 - ALPHA * np.cos(T)), rtol=1e-12)
    assert np.all(np.abs(r["L_rate"]) > 1e-6)
    Wg, Tg = grid(60)
    rg = evaluate_field(model, Wg, Tg, [lam, ALPHA, MU, RHO])
    speed = np.hypot(rg["W"], rg["theta"])
    assert np.nanmin(speed) > 1e-4


def test_slow_state_recovers_precession_amplitude_and_phase():
    """A state built on the nutation of (W, Theta) with amplitude c and phase nu maps back to them (to O(c^2))."""
    from tippe_bif.analysis.projection import slow_state

    lam, W, T, c = 0.9, 1.4, 1.1, 1e-4
    ev = evaluate_field("viscous", W, T, [lam, ALPHA, MU, RHO])
    omega0 = float(ev["omega0"])
    u, ups = W * np.cos(T) - 1 / W, W - np.cos(T) / W
    for nu in np.linspace(-3, 3, 7):
        angle = T + c * np.cos(nu)
        state = [0, 0, -c * omega0 * np.sin(nu), (ups - u * np.cos(angle)) / np.sin(angle), u / lam, angle, 0, 0]
        got = slow_state(state, {"lam": lam, "alpha": ALPHA, "mu": MU, "rho": RHO}, W_guess=W)
        assert got["W"] == pytest.approx(W, abs=1e-12) and got["theta"] == pytest.approx(T, abs=1e-12)
        assert got["c"] == pytest.approx(c, rel=1e-3)
        assert np.angle(np.exp(1j * (got["nu"] - nu))) == pytest.approx(0, abs=1e-3)
