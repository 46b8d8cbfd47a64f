"""Benchmark: lam-continuation of the rolling family at fixed Jellett constant L, tippe_bif against plain numpy.

The families of studies/lambda_sweep.yaml at L = 2.1 (two folds, one upright BP) and L = 3.0 (an upright and an
inverted BP, a gap between them), lam in [0.6, 1.5], alpha = 0.2.  Both pieces of each family, their folds LP and
their ends on the vertical states BP.

Baseline (written here, independent of the package): a plain numpy pseudo-arclength script in the unknowns
y = (W, x = cos Theta, lam) with closed forms and an analytic Jacobian.  From the definitions of the regular
precession (docs/theory.md)

    u = W x - 1/W,   ups = W - x/W,   L = ups - alpha u,
    rolling = u/lam - (x - alpha) W     (zero: no slip; on x = +-1 it gives W^2 = 1/((1 - lam) x + lam alpha),
                                          the BP closed forms of studies/lambda_sweep.yaml),

    d rolling/dW = (x + 1/W^2)/lam - (x - alpha),  d rolling/dx = W/lam - W,  d rolling/dlam = -u/lam^2,
    dL/dW = 1 + x/W^2 - alpha (x + 1/W^2),         dL/dx = -1/W - alpha W,    dL/dlam = 0.

Same step control as the package (initial 0.01, max 0.05 in the scaled unknowns y / (1, 0.2, 0.2)), seeds from
a (lam, Theta) scan, ends pinned exactly on the window (x = +-1 is a BP), folds located by Illinois iteration on
the chord.  tippe_bif's `lambda_continuation` does more per point (the HB test function, and the stability
indicators sigma and growth on every point): it is timed as a user calls it, after a first call in the process
that builds the continuation core's kernels (CasADi Functions shared by every L; its time is printed too).  The script checks that both find
the same LP and BP (lam, W, cos Theta) to 1e-12 and prints times and the ratio tippe_bif / baseline.
"""

from __future__ import annotations

import time

import numpy as np

import tippe_bif as tb
from timing import best_times

ALPHA, MU, RHO = 0.2, 2.25, 0.07
LAM_RANGE = (0.6, 1.5)
W_MAX = 20.0
FAMILIES = (2.1, 3.0)
SCALE = np.array([1.0, 0.2, 0.2])
FTOL, XTOL, MAX_ITER = 1e-12, 1e-10, 12


class RollingFamily:
    """F(v) = (rolling, L - L0) and its Jacobian in the scaled unknowns v = (W, x, lam) / SCALE."""

    def __init__(self, L0: float, alpha: float = ALPHA) -> None:
        self.L0, self.alpha = L0, alpha

    def FJ(self, v):
        W, x, lam = v * SCALE
        a = self.alpha
        u = W * x - 1 / W
        F = np.array([u / lam - (x - a) * W, W - x / W - a * u - self.L0])
        J = np.array(
            [
                [(x + 1 / W**2) / lam - (x - a), W / lam - W, -u / lam**2],
                [1 + x / W**2 - a * (x + 1 / W**2), -1 / W - a * W, 0.0],
            ]
        )
        return F, J * SCALE


def tangent(J, t_ref=None):
    (a0, a1, a2), (b0, b1, b2) = J
    t = np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])  # spans the kernel of J (2 x 3)
    t /= np.sqrt(t @ t)
    if t_ref is not None and t @ t_ref < 0:
        t = -t
    return t


def newton(fam, v, c, c_value):
    """Newton on [F(v); c.v - c_value] = 0; (v, iterations) or None."""
    last = np.inf
    M, r = np.empty((3, 3)), np.empty(3)
    M[2] = c
    for k in range(MAX_ITER + 1):
        F, J = fam.FJ(v)
        if not np.isfinite(F).all():
            return None
        if np.abs(F).max() <= FTOL and last <= XTOL:
            return v, k, J
        if k == MAX_ITER:
            return None
        M[:2] = J
        r[:2], r[2] = F, c @ v - c_value
        dv = np.linalg.solve(M, -r)
        step = np.abs(dv).max()
        if k >= 1 and step > 10 * XTOL and step > last:
            return None
        v, last = v + dv, step
    return None


def trace(fam, v0, t0, lower, upper, h0=0.01, h_max=0.05, h_min=1e-9):
    """One direction from v0 along t0 until a bound is reached: points, tangents, the bound's coordinate."""
    pts, tans = [v0], [t0]
    v, t, h = v0, t0, h0
    while len(pts) < 5000:
        pred = v + h * t
        res = newton(fam, pred, t, t @ pred)
        if res is None or tangent(res[2], t) @ t < np.cos(0.3):
            h *= 0.5
            if h < h_min:
                return pts, tans, None
            continue
        vn, its, J = res
        out = np.flatnonzero((vn < lower) | (vn > upper))
        if out.size:  # pin the first bound crossed on the chord and end there
            frac = [((lower[i] if vn[i] < lower[i] else upper[i]) - v[i]) / (vn[i] - v[i]) for i in out]
            i = int(out[np.argmin(frac)])
            value = lower[i] if vn[i] < lower[i] else upper[i]
            e = np.zeros(3)
            e[i] = 1.0
            guess = v + min(frac) * (vn - v)
            guess[i] = value
            end = newton(fam, guess, e, value)
            if end is None:
                return pts, tans, None
            ve = end[0].copy()
            ve[i] = value
            pts.append(ve)
            tans.append(tangent(fam.FJ(ve)[1], t))
            return pts, tans, i
        t = tangent(J, t)
        pts.append(vn)
        tans.append(t)
        v = vn
        if its <= 3:
            h = min(1.5 * h, h_max)
        elif its >= 6:
            h *= 0.5
    return pts, tans, None


def locate_fold(fam, a, ta, b, tb_):
    """The point between a and b where the tangent's lam component vanishes (Illinois on the chord)."""
    d = (b - a) / np.linalg.norm(b - a)
    lo, hi = 0.0, float(np.linalg.norm(b - a))
    glo, ghi = ta[2], tb_[2]
    side, v_best = 0, a
    for _ in range(100):
        s = hi - ghi * (hi - lo) / (ghi - glo)
        guess = a + s * d
        res = newton(fam, guess, d, d @ a + s)
        if res is None:
            break
        v_best, g = res[0], tangent(res[2], ta)[2]
        if g == 0 or hi - lo <= 1e-13:
            break
        if (g > 0) == (ghi > 0):
            hi, ghi = s, g
            if side == 1:
                glo *= 0.5
            side = 1
        else:
            lo, glo = s, g
            if side == -1:
                ghi *= 0.5
            side = -1
        if abs(g) < 1e-15:
            break
    return v_best


def seeds(fam, lo, hi, n_lam=13, n_theta=61):
    """Points of the family on a (lam, Theta) scan (W from the no-slip closed form), corrected at fixed lam."""
    out = []
    x = np.cos(np.linspace(1e-3, np.pi - 1e-3, n_theta))
    e_lam = np.array([0.0, 0.0, 1.0])
    for lam in np.linspace(lo, hi, n_lam):
        den = (1 - lam) * x + lam * fam.alpha
        for sign in (1.0, -1.0):
            with np.errstate(all="ignore"):
                W = sign / np.sqrt(den)
                u = W * x - 1 / W
                val = np.where(np.abs(W) < W_MAX, W - x / W - fam.alpha * u - fam.L0, np.nan)
            k = np.flatnonzero(np.isfinite(val[:-1]) & np.isfinite(val[1:]) & (val[:-1] * val[1:] <= 0))
            for i in k:
                xi = x[i] + (x[i + 1] - x[i]) * val[i] / (val[i] - val[i + 1])
                guess = np.array([sign / np.sqrt((1 - lam) * xi + lam * fam.alpha), xi, lam]) / SCALE
                res = newton(fam, guess, e_lam, lam / SCALE[2])
                if res is not None:
                    out.append(res[0])
    return out


def numpy_family(L0, lo=LAM_RANGE[0], hi=LAM_RANGE[1]):
    """Both pieces of the family: list of (points (m, 3) in (W, x, lam), [LP points], [BP points])."""
    fam = RollingFamily(L0)
    lower = np.array([-W_MAX, -1.0, lo]) / SCALE
    upper = np.array([W_MAX, 1.0, hi]) / SCALE
    pieces = []
    for seed in seeds(fam, lo, hi):
        if any(np.min(np.linalg.norm(P - seed, axis=1)) < 0.05 for P, _, _ in pieces):
            continue
        t0 = tangent(fam.FJ(seed)[1])
        fwd, tf, end_f = trace(fam, seed, t0, lower, upper)
        bwd, tbk, end_b = trace(fam, seed, -t0, lower, upper)
        P = np.array(bwd[::-1] + fwd[1:])
        T = np.array([-t for t in tbk[::-1]] + tf[1:])
        folds = [
            locate_fold(fam, P[k], T[k], P[k + 1], T[k + 1])
            for k in np.flatnonzero(np.sign(T[:-1, 2]) * np.sign(T[1:, 2]) < 0)
        ]
        bps = [P[i] for i, end in ((0, end_b), (-1, end_f)) if end == 1]  # ends on x = cos Theta = +-1
        pieces.append((P, [f * SCALE for f in folds], [b * SCALE for b in bps]))
    return [(P * SCALE, lps, bps) for P, lps, bps in pieces]


def package_family(L0):
    return tb.lambda_continuation("viscous", L=L0, lam_range=LAM_RANGE, alpha=ALPHA, mu=MU, rho=RHO, W_max=W_MAX)


def special_points_numpy(pieces):
    return sorted(
        ("LP" if j == 0 else "BP", *p) for P, lps, bps in pieces for j, pts in enumerate((lps, bps)) for p in pts
    )


def special_points_package(branches):
    return sorted(
        (sp.label, sp.W, np.cos(sp.theta), sp.lam)
        for br in branches
        for sp in br.special_points
        if sp.label in ("LP", "BP")
    )


def main():
    t0 = time.perf_counter()
    package_family(FAMILIES[0])  # builds the CasADi kernels, once per process (a sweep in L shares them)
    t_first = time.perf_counter() - t0
    worst = 0.0
    for L0 in FAMILIES:
        ours, theirs = special_points_package(package_family(L0)), special_points_numpy(numpy_family(L0))
        assert [p[0] for p in ours] == [p[0] for p in theirs], (ours, theirs)
        for a, b in zip(ours, theirs):
            # cos Theta near the vertical: compare x directly (arccos would amplify rounding)
            worst = max(worst, max(abs(a[1] - b[1]), abs(a[2] - b[2]), abs(a[3] - b[3])))
        print(f"L = {L0}: " + ", ".join(f"{p[0]} at lam = {p[3]:.12f}" for p in ours))
    t_pkg, t_np = best_times(
        [lambda: [package_family(L0) for L0 in FAMILIES], lambda: [numpy_family(L0) for L0 in FAMILIES]], repeats=15
    )
    print(f"largest difference of the LP/BP points (W, cos Theta, lam) between the two: {worst:.1e}")
    assert worst <= 1e-12, "the two continuations disagree: the timing would compare different work"
    print(
        f"lambda-continuation at L = {', '.join(map(str, FAMILIES))}: tippe_bif {t_pkg * 1e3:.1f} ms, "
        f"numpy closed forms {t_np * 1e3:.1f} ms, ratio tippe_bif / numpy = {t_pkg / t_np:.2f}"
    )
    print(f"(the first family in a process also builds the kernels: {t_first * 1e3:.0f} ms, once)")


if __name__ == "__main__":
    main()
