"""Property test of `stability_chart` over random lam ranges in (0, 2] (issue 9: it used to fail on ordinary ranges).

Checked from outside the code: every locus point lies inside the chart's bounds and solves its defining equations,
written here independently in numpy from the definitions (docs/theory.md):

  u = W x - 1/W,  ups = W - x/W  (x = cos Theta),  L = ups - alpha u,
  rolling = u/lam - (x - alpha) W,  fold = d(rolling, L)/d(W, x),

and the BP loci agree with their closed forms (studies/lambda_sweep.yaml):
  L_BP0 = (1 - alpha)(W0 - 1/W0),  W0 = 1/sqrt(1 - lam + lam alpha),
  L_BPpi = (1 + alpha)(Wpi + 1/Wpi), Wpi = 1/sqrt(lam (1 + alpha) - 1).
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import tippe_bif as tb

MU, RHO, W_MAX = 2.25, 0.07, 20.0


def rolling(W, x, lam, alpha):
    return (W * x - 1 / W) / lam - (x - alpha) * W


def jellett(W, x, alpha):
    return (W - x / W) - alpha * (W * x - 1 / W)


def fold(W, x, lam, alpha):
    dr_dW = (x + 1 / W**2) / lam - (x - alpha)
    dr_dx = W / lam - W
    dL_dW = 1 + x / W**2 - alpha * (x + 1 / W**2)
    dL_dx = -1 / W - alpha * W
    return dr_dW * dL_dx - dr_dx * dL_dW


def check_chart(model, lo, hi, alpha):
    loci, points = tb.stability_chart(model, lam_range=(lo, hi), alpha=alpha, mu=MU, rho=RHO, W_max=W_MAX)
    for locus in loci:
        lam, W, th, L = (np.asarray(a, dtype=float) for a in (locus.lam, locus.W, locus.theta, locus.L))
        assert len(lam) >= 2 and np.all(np.isfinite(np.concatenate([lam, W, th, L])))
        tol = 1e-12
        assert np.all((lam >= lo - tol) & (lam <= hi + tol)), locus.label
        assert np.all(np.abs(W) <= W_MAX + tol) and np.all((th >= 0) & (th <= np.pi)), locus.label
        x = np.cos(th)
        scale = 1 + np.abs(W) + 1 / np.abs(W)
        assert np.max(np.abs(rolling(W, x, lam, alpha)) / scale) < 1e-9, locus.label
        assert np.max(np.abs(L - jellett(W, x, alpha)) / scale) < 1e-9, locus.label
        if locus.label == "LP":
            assert np.max(np.abs(fold(W, x, lam, alpha)) / scale**2) < 1e-9
        if locus.label in ("BP0", "BPpi"):
            up = locus.label == "BP0"
            assert np.all(th == (0.0 if up else np.pi))
            den = 1 - lam + lam * alpha if up else lam * (1 + alpha) - 1
            W_abs = 1 / np.sqrt(den)  # L is odd in W
            L_abs = (1 - alpha) * (W_abs - 1 / W_abs) if up else (1 + alpha) * (W_abs + 1 / W_abs)
            W_closed, L_closed = np.sign(W) * W_abs, np.sign(W) * L_abs
            assert np.max(np.abs(W - W_closed) / scale) < 1e-9
            assert np.max(np.abs(L - L_closed) / scale) < 1e-9
    # A BP locus exists for each sign of W wherever the closed form reaches |W| < W_max well inside the range
    for label, den in (("BP0", lambda lm: 1 - lm + lm * alpha), ("BPpi", lambda lm: lm * (1 + alpha) - 1)):
        grid = np.linspace(lo, hi, 201)
        found = [lc for lc in loci if lc.label == label]
        if np.any(den(grid) > (1.2 / W_MAX) ** 2):  # |W| < W_max / 1.2 somewhere: both signs must be there
            assert len(found) == 2, label
        elif not np.any(den(grid) > (1 / W_MAX) ** 2):  # |W| > W_max everywhere: none
            assert not found, label
    for p in points:
        assert lo - 1e-12 <= p.lam <= hi + 1e-12


@pytest.mark.slow
@settings(max_examples=10, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    lo=st.floats(0.05, 1.9),
    width=st.floats(0.02, 1.0),
    alpha=st.sampled_from([0.1, 0.2, 0.35]),
    model=st.sampled_from(["viscous", "dry"]),
)
@example(lo=0.7, width=0.6, alpha=0.2, model="viscous")  # the range of issue 9
@example(lo=0.7, width=0.6, alpha=0.2, model="dry")
def test_stability_chart_on_random_lambda_ranges(lo, width, alpha, model):
    check_chart(model, lo, min(lo + width, 2.0), alpha)
