"""The Pade-versus-exact comparison's own machinery, checked against limits it must reach.

The finite-amplitude spin decay averages the pivot-torque balance over a frictionless nutation integrated in full:
as the amplitude c -> 0 the period must tend to 2 pi / omega0 and the average to the averaged (zero-amplitude)
L_rate.  On the no-slip curve the slip oscillates through zero with amplitude ~ c, so the approach is O(c^2) for
the exact law (smooth in the slip) and O(c) for the Pade law (|v| enters its torque linearly).
"""

import numpy as np

from tippe_bif.analysis import friction_comparison as fc
from tippe_bif.model.averaged import evaluate_field

LAM, P = 0.9, [0.9, 0.2, 2.25, 0.07]


def test_small_nutation_period_and_mean_rate_tend_to_the_averaged_ones():
    W, th = 1.4, 1.6  # off the no-slip curve: both laws smooth along a small orbit
    ev = {m: evaluate_field(m, W, th, P) for m in ("contensou", "contensou_exact")}
    states, period = fc.frictionless_orbit(W, th, 1e-3, lam=LAM)
    assert abs(period * float(ev["contensou"]["omega0"]) / (2 * np.pi) - 1) < 1e-5
    for model, e in ev.items():
        mean = fc.orbit_mean_jellett_rate(model, states, lam=LAM)
        assert abs(mean - float(e["L_rate"])) < 1e-5 * abs(float(e["L_rate"]))


def test_on_the_no_slip_curve_the_pade_kink_shows_at_first_order_in_the_amplitude():
    W, th = fc.no_slip_curve(LAM, theta=[1.0])
    zero = {m: float(evaluate_field(m, W, th, P)["L_rate"][0]) for m in ("contensou", "contensou_exact")}
    assert abs(zero["contensou"] - zero["contensou_exact"]) < 1e-12  # both have m(0) = 3 pi / 16
    gaps = {m: [] for m in zero}
    for c in (1e-3, 2e-4):
        states, _ = fc.frictionless_orbit(W[0], th[0], c, lam=LAM)
        for m in zero:
            gaps[m].append(fc.orbit_mean_jellett_rate(m, states, lam=LAM) - zero[m])
    assert 4.5 < gaps["contensou"][0] / gaps["contensou"][1] < 5.5  # O(c)
    assert 23 < gaps["contensou_exact"][0] / gaps["contensou_exact"][1] < 27  # O(c^2)
    assert gaps["contensou"][0] > 0 and gaps["contensou_exact"][0] > 0  # a nutating top's spin decays more slowly


def test_pade_errors_peak_where_the_issue_says():
    r = fc.law_comparison(np.geomspace(1e-3, 1e3, 6001))
    i, j = np.argmax(np.abs(r["f_rel_error"])), np.argmax(np.abs(r["m_rel_error"]))
    assert 0.85 < r["s"][i] < 0.95 and 0.38 < -r["f_rel_error"][i] < 0.40
    assert 0.5 < r["s"][j] < 0.6 and 0.47 < -r["m_rel_error"][j] < 0.49
    assert np.all(r["f_pade"] <= r["f_exact"] + 1e-15) and np.all(r["m_pade"] <= r["m_exact"] + 1e-15)
