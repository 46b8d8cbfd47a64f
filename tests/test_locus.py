"""Two-parameter loci of the rolling family's special points (tippe_bif.locus) against closed forms
(tests/rolling_closed_forms.py), stability_chart and lambda_continuation."""

import numpy as np
import pytest

import tippe_bif as tb
from rolling_closed_forms import L_upright, closed_fold, lp_bp_inverted, lp_bp_upright


def test_lp_bp_at_alpha_02_is_the_stability_chart_point_and_the_locus_is_the_closed_form():
    (up,) = tb.locus("viscous", "LP-BP", vary=("lam", "alpha"), ranges=((0.6, 1.6), (0.01, 0.5)), alpha=0.2)
    assert up.note == "upright" and up.start.p2 == 0.2
    _, points = tb.stability_chart("viscous")
    (chart,) = [p for p in points if p.label == "LP-BP" and p.W > 0]  # and its mirror image W < 0
    assert (up.start.p1, up.start.L, up.start.W) == pytest.approx((chart.lam, chart.L, chart.W), abs=1e-9)
    assert (round(up.start.p1, 3), round(up.start.L, 3)) == (1.092, 1.964)  # the README's numbers
    assert np.abs(lp_bp_upright(up.p1, up.p2)).max() < 1e-10
    assert up.residual < 1e-10 and len(up) > 20
    # the inverted LP-BP exists only below alpha ~ 0.0718: none located at alpha = 0.2, a closed curve-piece at 0.05
    loci = tb.locus("viscous", "LP-BP", vary=("lam", "alpha"), ranges=((0.9, 1.6), (0.005, 0.2)), alpha=0.05)
    (inv,) = [lo for lo in loci if lo.note == "inverted"]  # both roots at alpha = 0.05 start the same curve
    assert np.abs(lp_bp_inverted(inv.p1, inv.p2)).max() < 1e-10
    assert inv.p2.max() == pytest.approx(0.0718, abs=2e-4)
    assert any(sp.label == "LP" for sp in inv.special_points)  # it folds in alpha there


def test_bp0_locus_is_the_closed_form_and_stability_charts():
    (bp,) = tb.locus("dry", "BP0", vary=("lam", "L"), ranges=((0.6, 1.5), (0.0, 10.0)), L=2.1)
    np.testing.assert_allclose(bp.p2, L_upright(bp.p1, 0.2), rtol=1e-10)
    loci, _ = tb.stability_chart("dry")
    chart = [lo for lo in loci if lo.label == "BP0" and lo.W.mean() > 0][0]
    np.testing.assert_allclose(chart.L, L_upright(chart.lam, 0.2), rtol=1e-10)  # both are the same closed form
    assert bp.p1.min() == pytest.approx(chart.lam.min()) and bp.p2.max() == pytest.approx(10.0)


def test_lp_locus_in_alpha_lam_crosses_lambda_continuation_at_its_folds():
    """The fold locus at L = 2.1, started from the fold of the alpha-continuation at lam = 1.2, crosses
    alpha = 0.2 where lambda_continuation at L = 2.1 has its LPs (lam = 1.12 and 1.25 in the README)."""
    (lp,) = tb.locus("viscous", "LP", vary=("alpha", "lam"), ranges=((0.02, 0.5), (0.6, 1.6)), lam=1.2, L=2.1)
    assert lp.residual < 1e-10
    np.testing.assert_allclose(closed_fold(lp.p2, lp.p1)[2], 2.1, atol=1e-9)
    s = lp.p1 - 0.2
    crossings = []
    for i in np.flatnonzero(s[:-1] * s[1:] < 0):  # cubic through the four nearest points: lam at alpha = 0.2
        k = slice(max(i - 1, 0), i + 3)
        crossings.append(np.polyval(np.polyfit(s[k], lp.p2[k], 3), 0.0))
    lam_lps = sorted(
        sp.lam for b in tb.lambda_continuation("viscous", L=2.1) for sp in b.special_points if sp.label == "LP"
    )
    lam_lps = sorted({round(v, 9) for v in lam_lps})
    assert sorted(crossings) == pytest.approx(lam_lps, abs=1e-5)
    labels = [sp.label for sp in lp.special_points]
    assert "LP-BP" in labels  # the fold locus ends where the fold is born on upright spinning


def test_transition_locus_starts_at_boundary_transitions():
    found = tb.boundary_transitions("viscous", lam_range=(0.6, 1.5))
    loci = tb.locus("viscous", "transition", vary=("lam", "alpha"), ranges=((0.6, 1.5), (0.15, 0.25)))
    assert loci and all(lo.residual < 1e-10 for lo in loci)
    starts = sorted(round(lo.start.p1, 6) for lo in loci)
    assert set(starts) <= {round(t.lam, 6) for t in found}


def test_bad_input():
    with pytest.raises(ValueError, match="kind must be one of"):
        tb.locus("viscous", "HB", vary=("lam", "alpha"))
    with pytest.raises(ValueError, match="does not depend on L"):
        tb.locus("viscous", "LP-BP", vary=("lam", "L"))
    with pytest.raises(ValueError, match="outside its range"):
        tb.locus("viscous", "BP0", vary=("lam", "alpha"), ranges=((0.6, 1.5), (0.3, 0.5)), L=2.0)
    with pytest.raises(ValueError, match="no rolling family"):
        tb.locus("contensou", "LP", vary=("lam", "alpha"), L=2.0)


def test_group_boundaries_are_the_closed_form_borders():
    from tippe_bif.analysis.parameter_space import group_boundaries

    borders = group_boundaries(vary=("alpha", "lam"), ranges=((0.005, 0.5), (0.6, 1.6)))
    assert sorted(b.kind for b in borders) == ["BP0", "BPpi"]
    for b in borders:
        sign = 1 if b.kind == "BP0" else -1
        np.testing.assert_allclose(b.p2, 1 / (1 - sign * b.p1), atol=1e-10)
    # alpha fixed: the border is a line of constant lam across mu
    (line,) = group_boundaries(vary=("mu", "lam"), ranges=((0.5, 5.0), (0.6, 1.6)), alpha=0.2)
    assert line.kind == "BP0" and np.ptp(line.p2) < 1e-12 and line.p2[0] == pytest.approx(1.25, abs=1e-10)
    assert group_boundaries(vary=("mu", "rho"), ranges=((0.5, 5.0), (0.0, 0.5)), lam=1.1) == []
