"""Continuation of the rolling family in any parameter (tippe_bif.continuation), held against the closed forms
of tests/rolling_closed_forms.py."""

import numpy as np
import pytest

import tippe_bif as tb
from rolling_closed_forms import L_inverted, L_upright, closed_fold, on_family
from tippe_bif.model.parameters import ParameterError


def points(branches, label):
    return [sp for b in branches for sp in b.special_points if sp.label == label]


def test_vary_lam_is_lambda_continuation():
    a = tb.continuation("viscous", vary="lam", L=2.1, range=(0.6, 1.5))
    b = tb.lambda_continuation("viscous", L=2.1, lam_range=(0.6, 1.5))
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.W, y.W)
        np.testing.assert_array_equal(x.theta, y.theta)
        np.testing.assert_array_equal(x.stable, y.stable)
        np.testing.assert_array_equal(x.values, y.lam)
        assert [(p.label, p.lam) for p in x.special_points] == [(p.label, p.lam) for p in y.special_points]


@pytest.mark.parametrize("lam, alpha", [(1.1, 0.2), (1.2, 0.1), (1.5, 0.2), (0.9, 0.3)])
def test_vary_L_meets_closed_forms(lam, alpha):
    brs = tb.continuation("dry", vary="L", lam=lam, alpha=alpha, range=(0.0, 40.0))
    assert brs and all(len(b) > 10 for b in brs)
    for b in brs:
        res, L = on_family(b.W, b.theta, lam, alpha)
        assert res.max() < 1e-10
        np.testing.assert_allclose(L, b.values, atol=1e-10)
    bps = points(brs, "BP")
    for sp in bps:
        expected = L_upright(lam, alpha) if sp.theta < 1 else L_inverted(lam, alpha)
        assert sp.L == pytest.approx(expected, abs=1e-10)
    exists = [lam < 1 / (1 - alpha), lam > 1 / (1 + alpha)]
    assert sorted(sp.theta > 1 for sp in bps) == [flag for flag, e in zip((False, True), exists) if e]
    lps = points(brs, "LP")
    if lam > 1 / (1 - alpha**2) and abs(np.cos(closed_fold(lam, alpha)[1])) < 1:
        W, th, Lf = closed_fold(lam, alpha)
        assert len(lps) == 1
        assert (lps[0].W, lps[0].theta, lps[0].L) == pytest.approx((W, th, Lf), abs=1e-8)
    else:
        assert not lps


def test_vary_alpha_points_and_bp():
    lam, L = 1.1, 2.1
    brs = tb.continuation("viscous", vary="alpha", lam=lam, L=L, range=(0.02, 0.5))
    assert brs
    for b in brs:
        res, Lv = on_family(b.W, b.theta, lam, b.values)
        assert res.max() < 1e-10 and np.abs(Lv - L).max() < 1e-10
    (bp,) = [sp for sp in points(brs, "BP") if sp.W > 0]
    assert L_upright(lam, bp.parameters["alpha"]) == pytest.approx(L, abs=1e-10)


def test_fold_in_L_is_a_fold_in_lam():
    """The LP of the family at fixed lam (continued in L) is on the LP locus: lambda_continuation at that L has an
    LP at that lam, with the same state."""
    (lp,) = points(tb.continuation("viscous", vary="L", lam=1.1, range=(0.0, 10.0)), "LP")
    lps = points(tb.lambda_continuation("viscous", L=lp.L, lam_range=(1.0, 1.2)), "LP")
    near = min(lps, key=lambda p: abs(p.lam - 1.1))
    assert (near.lam, near.W, near.theta) == pytest.approx((1.1, lp.W, lp.theta), abs=1e-6)


def test_vary_mu_moves_only_the_nutation():
    brs = tb.continuation("viscous", vary="mu", lam=1.1, L=2.5, range=(0.5, 10.0))
    assert brs
    for b in brs:
        assert np.ptp(b.W) < 1e-12 and np.ptp(b.theta) < 1e-12  # the rolling family does not depend on mu
        assert b.values.min() == pytest.approx(0.5) and b.values.max() == pytest.approx(10.0)
        for k in np.linspace(0, len(b) - 1, 5).astype(int):  # the growth rate it carries is that at its own mu
            rate = tb.averaged_rates("viscous", b.W[k], b.theta[k], lam=1.1, mu=b.values[k])["c"]
            assert b.indicators["growth"][k] == pytest.approx(float(rate), rel=1e-10)
        assert len({round(float(g), 6) for g in b.indicators["growth"]}) > 10  # it does change with mu


def test_bad_input_and_contensou():
    with pytest.raises(ValueError, match="vary must be one of"):
        tb.continuation("viscous", vary="beta", lam=1.1, L=2.0)
    with pytest.raises(ParameterError, match="alpha"):
        tb.continuation("viscous", vary="alpha", lam=1.1, L=2.0, range=(0.1, 1.5))
    with pytest.raises(ValueError, match="lam is required"):
        tb.continuation("viscous", vary="alpha", L=2.0)
    with pytest.raises(ValueError, match="no rolling equilibria"):
        tb.continuation("contensou", vary="L", lam=1.1)
