"""Special points: detection of test-function sign changes along a traced branch
and their location by a bracketing Illinois (modified regula falsi) iteration.

Between two consecutive branch points a and b the branch piece is parametrised by
sigma = d.(u - u_a), d the unit chord b - a, so every trial sigma defines a unique
point of F = 0 (bordered corrector with constraint d.u = d.u_a + sigma). Trial
points are predicted from the nearest already corrected point along its tangent;
as the bracket collapses the predictions become very accurate. Next to a branch
point another solution curve is within reach of the corrector, so every trial
point must also pass a reversibility test (predicting back from it recovers its
source point); failing trials are approached in halved chord steps instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .newton import bordered_newton


@dataclass
class TracePoint:
    """A branch point in scaled coordinates, as the tracer produces it."""

    u: np.ndarray
    t: np.ndarray
    g: np.ndarray  # test values, in problem.labels order
    iterations: int
    step: float
    det: float = 0.0  # det [J; t^T], used by the tracer's branch-jump check


@dataclass
class Located:
    point: TracePoint
    sigma: float
    label_index: int
    converged: bool
    iterations: int


class _ChordPiece:
    """The branch piece between a and b, parametrised by sigma in [0, L]."""

    def __init__(self, problem, settings, a: TracePoint, b: TracePoint) -> None:
        self.p = problem
        self.s = settings
        self.a = a
        chord = b.u - a.u
        self.L = float(np.linalg.norm(chord))
        self.d = chord / self.L
        # (sigma, point, tangent used for predictions from that point)
        self.known: list[tuple[float, TracePoint, np.ndarray]] = [(0.0, a, a.t), (self.L, b, b.t)]

    def _correct(self, sigma: float, src_sigma: float, src_u: np.ndarray, src_t: np.ndarray):
        d, s = self.d, self.s
        dt = float(d @ src_t)
        if dt <= 1e-3:
            return None
        delta = abs(sigma - src_sigma)
        pred = src_u + (sigma - src_sigma) / dt * src_t
        res = bordered_newton(
            self.p,
            pred,
            d,
            float(d @ self.a.u) + sigma,
            ftol=s.ftol,
            xtol=s.xtol,
            max_iter=s.newton_max_iter,
            max_distance=2.0 * delta / dt + 10.0 * s.xtol,
            polish=2,
        )
        return res if res.ok else None

    def _attempt(
        self, sigma: float, src_sigma: float, src: TracePoint, src_t: np.ndarray
    ) -> tuple[TracePoint, np.ndarray] | None:
        s = self.s
        res = self._correct(sigma, src_sigma, src.u, src_t)
        if res is None:
            return None
        t, _det, g, singular = self.p.oriented_tangent(res.u, res.J, src_t, s.rank_tol)
        if singular:
            # On a branch point the kernel is 2-D and the SVD vector arbitrary; the
            # branch's own tangent there is the limit of its neighbours'.
            t = src_t.copy()
            g = self.p.test_values(res.u, res.J, t)
        pt = TracePoint(res.u, t, g, res.iterations, 0.0)
        delta = abs(sigma - src_sigma)
        # From very close by the prediction is so accurate that a jump could only
        # land within roundoff of a branch point, where the tangent is itself
        # ill-determined: keep the point but predict onwards with the old tangent.
        if delta <= 1e-7 * (1.0 + float(np.max(np.abs(src.u)))):
            return pt, src_t
        if self.d @ t <= 0 or t @ src_t < math.cos(s.max_angle):
            return None
        # Reversibility: predicting back from the new point must recover the source.
        # A point on another curve through a nearby branch point fails this (the
        # back prediction stays on that curve, which is away from the source),
        # however small the crossing angle.
        back = self._correct(src_sigma, sigma, pt.u, t)
        if back is None or np.linalg.norm(back.u - src.u) > 1e-8 * (1.0 + float(np.max(np.abs(src.u)))):
            return None
        return pt, t

    def point(self, sigma: float, budget: int = 16) -> TracePoint | None:
        """Corrected point at sigma. If the prediction from the nearest known point
        fails, walk towards sigma in halved chord steps (a small natural-parameter
        continuation in sigma), keeping the intermediate points as known points."""
        scale = max(self.L, abs(sigma), 1.0)
        for _ in range(budget):
            s_k, p_k, t_k = min(self.known, key=lambda item: abs(item[0] - sigma))
            if s_k == sigma:
                return p_k
            target = sigma
            for _ in range(40):
                out = self._attempt(target, s_k, p_k, t_k)
                if out is not None:
                    break
                target = s_k + 0.5 * (target - s_k)
                if abs(target - s_k) <= 1e-15 * scale:
                    return None
            else:
                return None
            self.known.append((target, out[0], out[1]))
            if target == sigma:
                return out[0]
        return None


def locate_zero(problem, settings, a: TracePoint, b: TracePoint, k: int) -> Located:
    """Zero of test function k between branch points a and b (g_a * g_b < 0) by
    Illinois iteration on the chord parameter."""
    piece = _ChordPiece(problem, settings, a, b)
    lo, glo = 0.0, float(a.g[k])
    hi, ghi = piece.L, float(b.g[k])
    # True values at the bracket ends (glo/ghi get halved by the Illinois rule).
    true_lo, true_hi = glo, ghi
    side = 0
    prev_sigma = None
    best = None
    tol = settings.locate_tol

    def certified(g: float) -> bool:
        # Position error estimate |g| / slope, the slope taken over the current bracket.
        slope = abs(true_hi - true_lo) / max(hi - lo, 1e-300)
        return g == 0.0 or hi - lo <= tol or abs(g) <= 100.0 * tol * slope

    for _ in range(settings.locate_max_iter):
        sigma = hi - ghi * (hi - lo) / (ghi - glo)
        if not (lo < sigma < hi) or not np.isfinite(sigma):
            sigma = 0.5 * (lo + hi)
        pt = piece.point(sigma)
        if pt is None:
            # The secant point may sit where the corrector is ill-posed; the
            # midpoint is a safe fallback that still shrinks the bracket.
            sigma = 0.5 * (lo + hi)
            pt = piece.point(sigma)
            if pt is None:
                if best is not None:
                    best.converged = certified(float(best.point.g[k]))
                break
        g = float(pt.g[k])
        if best is None or abs(g) <= abs(best.point.g[k]) or abs(sigma - best.sigma) > hi - lo:
            best = Located(pt, sigma, k, False, pt.iterations)
        if g == 0.0 or (prev_sigma is not None and abs(sigma - prev_sigma) <= tol) or hi - lo <= tol:
            best = Located(pt, sigma, k, certified(g), pt.iterations)
            break
        if (g > 0) == (ghi > 0):
            hi, ghi, true_hi = sigma, g, g
            if side == 1:
                glo *= 0.5
            side = 1
        else:
            lo, glo, true_lo = sigma, g, g
            if side == -1:
                ghi *= 0.5
            side = -1
        prev_sigma = sigma
    if best is None:
        end = a if abs(a.g[k]) <= abs(b.g[k]) else b
        return Located(end, 0.0 if end is a else piece.L, k, False, 0)
    return best


def find_sign_changes(values: np.ndarray, noise_floor: float, closed: bool) -> list[tuple[str, int, int]]:
    """Sign changes of one test function along a branch.

    Returns ("bracket", i, i+1) for a change between neighbours and ("exact", j, j)
    when a run of exact zeros starting at j separates opposite signs. Non-finite
    values break the sequence. On a closed loop (last point == first point) a zero
    exactly at the start is checked across the seam."""
    out: list[tuple[str, int, int]] = []
    vals: list[float] = np.asarray(values, dtype=float).tolist()  # Python floats: a scalar test on them is ~10x cheaper
    m = len(vals)
    last = None  # index of the last finite nonzero value
    for i in range(m):
        v = vals[i]
        if not math.isfinite(v):
            last = None
            continue
        if v == 0.0:
            continue
        if last is not None and (v > 0) != (vals[last] > 0):
            if max(abs(v), abs(vals[last])) > noise_floor:
                if last == i - 1:
                    out.append(("bracket", last, i))
                else:
                    out.append(("exact", last + 1, last + 1))
        last = i
    if closed and m >= 3 and vals[0] == 0.0:
        nz = [i for i in range(1, m - 1) if math.isfinite(vals[i]) and vals[i] != 0.0]
        if nz and (vals[nz[0]] > 0) != (vals[nz[-1]] > 0):
            out.append(("exact", 0, 0))
    return out
