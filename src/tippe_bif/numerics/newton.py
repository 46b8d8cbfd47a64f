"""Correctors onto F = 0 and the tangent (null vector) of the Jacobian.

The bordered corrector solves F(u) = 0 together with one linear constraint
c.u = c_value; with c the previous tangent this is Keller's pseudo-arclength
corrector, with c a unit coordinate vector it pins a coordinate (window
boundary, target, grid edge), with c a chord direction it parametrises a
branch piece for locating zeros of test functions. Failures are reported with
a cause so that the tracer can give an honest stop reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from .errors import NumericsError
from .small_linalg import null_vector


class NewtonStatus(StrEnum):
    """How a corrector ended (str-valued: the text in stop notes and messages is the value)."""

    CONVERGED = "converged"
    DOMAIN = "domain"  # F or J non-finite, or domain predicate false
    SINGULAR = "singular"  # bordered matrix exactly singular, or rank-deficient J at the result
    DIVERGED = "diverged"  # Newton steps stopped contracting
    MAX_ITER = "max_iterations"
    TOO_FAR = "too_far"  # the iterate wandered beyond the allowed distance
    STAGNATED = "stagnated"  # steps at roundoff level but |F| > ftol: ftol unreachable here


# the module-level names the tracer and the curve search use
CONVERGED = NewtonStatus.CONVERGED
DOMAIN = NewtonStatus.DOMAIN
SINGULAR = NewtonStatus.SINGULAR
DIVERGED = NewtonStatus.DIVERGED
MAX_ITER = NewtonStatus.MAX_ITER
TOO_FAR = NewtonStatus.TOO_FAR
STAGNATED = NewtonStatus.STAGNATED

__all__ = ["NewtonResult", "NewtonStatus", "bordered_newton", "min_norm_newton", "null_vector"]


@dataclass
class NewtonResult:
    status: str
    iterations: int
    u: np.ndarray | None = None
    F: np.ndarray | None = None
    J: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status == CONVERGED

    def solution(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, F, J) of a converged result (NumericsError, a ValueError, otherwise)."""
        if self.u is None or self.F is None or self.J is None:
            raise NumericsError(f"Newton gave no point ({self.status})")
        return self.u, self.F, self.J


def bordered_newton(problem, u0, c, c_value, *, ftol, xtol, max_iter, max_distance=np.inf, polish=0) -> NewtonResult:
    """Newton on [F(u); c.u - c_value] = 0 starting at u0.

    Converged when max|F| <= ftol at an iterate reached by a step with
    max|du| <= xtol, so the returned point is certified by an evaluation of F
    at that very point. ``polish`` extra iterations are then taken while the
    steps keep shrinking: next to a branch point F is tiny over a whole
    neighbourhood of the curve, so |F| <= ftol alone does not pin the point
    accurately enough for a good tangent there.

    This is the innermost loop of every continuation: each iteration is one call of the problem's fused kernel
    (`ContinuationProblem.newton_step`: F, J, the step and both norms)."""
    u = np.array(u0, dtype=float)
    c = np.asarray(c, dtype=float)
    zeros = np.zeros(len(u))
    check_distance = max_distance != np.inf
    last_step = np.inf
    small_fails = 0
    good_at = 0  # iteration at which |F| first met ftol (set together with `good`)
    good: NewtonResult | None = None
    for k in range(max_iter + polish + 1):
        ev = problem.newton_step(u, c, c_value)
        if ev is None:
            return good or NewtonResult(DOMAIN, k)
        F, J, du, fnorm, step = ev
        if good is None and last_step <= xtol and fnorm > ftol:
            # Roundoff-sized steps that do not reduce |F| below ftol.
            small_fails += 1
            if small_fails >= 2:
                return NewtonResult(STAGNATED, k)
        if good is not None:
            if fnorm > ftol:
                return good
            good = NewtonResult(CONVERGED, k, u, F.copy(), J.copy())
            if k >= good_at + polish:
                return good
        elif fnorm <= ftol and last_step <= xtol:
            good = NewtonResult(CONVERGED, k, u, F.copy(), J.copy())
            good_at = k
            if polish == 0:
                return good
        if k == max_iter and good is None:
            return NewtonResult(MAX_ITER, k)
        if math.isnan(du @ zeros):  # a NaN or an infinity: the bordered matrix is singular
            # Exactly singular (e.g. a trial point sitting on a branch point of a
            # one-equation problem, where J = 0): the least-squares step is still
            # meaningful and is zero when the point already solves the system.
            M = np.vstack([J, c[None, :]])
            du = np.linalg.lstsq(M, -np.append(F, c @ u - c_value), rcond=None)[0]
            if not np.isfinite(du).all():
                return good or NewtonResult(SINGULAR, k)
            step = float(np.abs(du).max())
        if good is not None and (step >= last_step or step == 0.0):
            return good
        # A Newton step larger than the previous one (above roundoff level) means
        # we are outside the basin; better to shrink the continuation step.
        if k >= 1 and step > 10.0 * xtol and step > last_step:
            return NewtonResult(DIVERGED, k + 1)
        u = u + du  # a new array: du, a view of the kernel's buffer, is not kept
        if check_distance:
            d = u - u0
            if math.sqrt(d @ d) > max_distance:
                return good or NewtonResult(TOO_FAR, k + 1)
        last_step = step
    return good or NewtonResult(MAX_ITER, max_iter)


def min_norm_newton(problem, u0, *, ftol, xtol, max_iter) -> NewtonResult:
    """Gauss-Newton with the Moore-Penrose pseudo-inverse (Allgower-Georg):
    moves a rough start point to a nearby point of F = 0 orthogonally."""
    u = np.array(u0, dtype=float)
    last_step = np.inf
    small_fails = 0
    for k in range(max_iter + 1):
        ev = problem.eval_FJ(u)
        if ev is None:
            return NewtonResult(DOMAIN, k)
        F, J = ev
        fnorm = float(np.max(np.abs(F)))
        if fnorm <= ftol and last_step <= xtol:
            return NewtonResult(CONVERGED, k, u, F, J)
        if last_step <= xtol:
            small_fails += 1
            if small_fails >= 2:
                return NewtonResult(STAGNATED, k)
        if k == max_iter:
            return NewtonResult(MAX_ITER, k)
        du = np.linalg.lstsq(J, -F, rcond=None)[0]
        if not np.all(np.isfinite(du)):
            return NewtonResult(SINGULAR, k)
        step = float(np.max(np.abs(du)))
        if k >= 1 and step > 10.0 * xtol and step > last_step:
            return NewtonResult(DIVERGED, k + 1)
        u = u + du
        last_step = step
    return NewtonResult(MAX_ITER, max_iter)
