"""The averaged slow system integrated in time against the full motion (analysis.validation).

First-order averaging makes an O(eps) error over times O(1/eps): over t = 1/eps the slow state of the full
motion (projected once per nutation period) and the averaged solution from the same slow state must stay
O(eps) apart, and the gap must shrink in proportion to eps.  The nutation amplitude is compared only where
both amplitudes exceed 10 eps: the full motion's nutation carries an O(eps) forced part, so ln c is
predicted to O(eps/c) only.
"""

import numpy as np
import pytest

from tippe_bif.analysis.validation import SLIDING_REASON, integrate_averaged, validate_averaging

LAM = 0.9
# one start per law, from the default-start candidates: the averaged motion stays in the theory's domain and
# moves appreciably (W by ~0.1-0.7, Theta by ~0.2-1.2) over t = 1/eps
STARTS = {"viscous": (-2.6, 0.35, 0.05), "dry": (-0.7, 1.25, 0.05), "contensou": (-0.7, 1.25, 0.05)}


@pytest.mark.parametrize("model", ["viscous", "dry", "contensou"])
@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_averaged_solution_follows_full_motion(model):
    eps = 1e-3
    row = validate_averaging(model, lam=LAM, eps=eps, starts=[STARTS[model]], t_max=1 / eps).rows[0]
    # measured (eps = 1e-3, t = 1/eps): viscous  dW 2.3e-3, dTheta 4.5e-3, dlnc(resolved) 1.1e-3
    #                                    dry      dW 4.8e-4, dTheta 2.3e-3, dlnc(resolved) 1.7e-2
    #                                    contensou dW 4.5e-4, dTheta 1.4e-3, dlnc(resolved) 1.7e-2
    # bounds: ~2x the largest measured value
    assert row["t_end"] > 0.6 / eps
    assert row["max_dW"] <= 0.01
    assert row["max_dTheta"] <= 0.01
    assert row["max_dlnc_resolved"] <= 0.035


@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_error_scales_with_eps_viscous():
    """Halving eps halves the O(eps) error; the remaining (W, Theta) gap is the O(c^2) drift correction.

    Measured (viscous, lam 0.9, start (-2.6, 0.35), t = 1/eps):
        c0     eps     max dW    max dTheta   max dlnc (resolved)
        0.05   1e-3    2.27e-3   4.47e-3      1.13e-3
        0.05   5e-4    2.24e-3   4.43e-3      0.57e-3
        0.02   1e-3    3.73e-4   7.40e-4      2.91e-3
        0.02   5e-4    3.66e-4   7.24e-4      1.44e-3
        0.01   1e-3    0.97e-4   1.93e-4      -
    The amplitude error scales with eps (ratio 2.0); the (W, Theta) error does not depend on eps but on c0^2
    (ratio 6.0 for c0 0.05/0.02, 3.9 for 0.02/0.01): it is the amplitude dependence of the drift, which the
    first-order theory (drift at the precession itself) leaves out.  The O(eps) part of it is below 1e-5.
    """
    W0, th0, _ = STARTS["viscous"]
    rows = {}
    for eps, c0 in ((1e-3, 0.02), (5e-4, 0.02), (1e-3, 0.01)):
        rows[eps, c0] = validate_averaging("viscous", lam=LAM, eps=eps, starts=[(W0, th0, c0)], t_max=1 / eps).rows[0]
    ratio_c = rows[1e-3, 0.02]["max_dlnc_resolved"] / rows[5e-4, 0.02]["max_dlnc_resolved"]
    assert 1.5 <= ratio_c <= 3.0, ratio_c
    ratio_eps = rows[1e-3, 0.02]["max_dTheta"] / rows[5e-4, 0.02]["max_dTheta"]
    assert 0.9 <= ratio_eps <= 1.2, ratio_eps  # not an O(eps) error ...
    ratio_amp = rows[1e-3, 0.02]["max_dTheta"] / rows[1e-3, 0.01]["max_dTheta"]
    assert 3.0 <= ratio_amp <= 5.0, ratio_amp  # ... but O(c0^2)


@pytest.mark.parametrize("model,start", [("viscous", (1.5, 1.2)), ("dry", (1.5, 1.2)), ("dry", (-1.1, 2.15))])
def test_integrate_averaged_conserves_jellett(model, start):
    eps = 1e-3
    sol = integrate_averaged(model, *start, 0.05, lam=LAM, eps=eps, t_grid=np.linspace(0, 3 / eps, 301))
    L = sol.jellett[np.isfinite(sol.jellett)]
    assert len(L) > 50
    assert np.max(np.abs(L - L[0])) <= 1e-9
    if model == "dry":  # these starts reach the rolling curve, where the motion stops (Filippov sliding)
        assert sol.stop_reason.startswith(SLIDING_REASON)
        U = sol.U[np.isfinite(sol.U)]
        assert abs(U[-1]) < 1e-6
        assert np.all(np.isnan(sol.log_a[-10:]))  # amplitude undefined on the sliding set
        assert np.all(sol.W[-10:] == sol.W[-1])


@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_validate_averaging_defaults_finite():
    # the slowest default start nutates with omega0 ~ 0.9: t_max = 40 gives it ~5 periods
    res = validate_averaging("viscous", lam=LAM, eps=0.05, t_max=40.0)
    assert len(res.rows) == 3 and len(res.series) == 3
    for row, ser in zip(res.rows, res.series):
        for k in ("W0", "theta0", "c0", "t_end", "max_dW", "max_dTheta", "max_dlnc", "final_dW", "final_dTheta"):
            assert np.isfinite(row[k]), (k, row)
        assert row["stop_full"] and row["stop_avg"]
        for k in (
            "t_full",
            "W_full",
            "theta_full",
            "c_full",
            "E_full",
            "L_full",
            "t_avg",
            "W_avg",
            "theta_avg",
            "c_avg",
            "E_avg",
            "L_avg",
        ):
            assert len(ser[k]) >= 5, k
        assert {"start", "stop_full", "stop_avg"} <= set(ser)
    starts = [(r["W0"], r["theta0"]) for r in res.rows]
    assert len(set(starts)) == 3
    # deterministic
    again = validate_averaging("viscous", lam=LAM, eps=0.05, t_max=40.0)
    assert [(r["W0"], r["theta0"], r["max_dW"]) for r in again.rows] == [
        (r["W0"], r["theta0"], r["max_dW"]) for r in res.rows
    ]
