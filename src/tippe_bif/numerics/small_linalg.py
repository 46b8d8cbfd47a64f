"""numpy's LAPACK kernels for the tiny dense matrices of a continuation, without the per-call wrapper cost.

`numpy.linalg.solve`, `svd` and `det` spend ~4 us per call on argument checks and error-state contexts around a
~1 us LAPACK call on a 3 x 3 matrix; the tracer makes thousands of such calls.  These functions call the same
gufuncs numpy's wrappers call (bit-identical results) on float64 arrays.  Instead of raising LinAlgError they
return non-finite values for a singular system (the callers test for that); call them under
``np.errstate(invalid="ignore")`` where the FP warning would be noise.  Where numpy's private module is missing,
the public functions are used (logged once at INFO).
"""

from __future__ import annotations

import logging

import numpy as np

from tippe_bif.logs import log_once

log = logging.getLogger(__name__)

try:  # the gufuncs behind numpy.linalg (numpy 1.x and 2.x)
    from numpy.linalg import _umath_linalg as _gufuncs

    _solve1 = _gufuncs.solve1
    _svd_full = _gufuncs.svd_f
    _det = _gufuncs.det
    _FAST = True
except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    _FAST = False


def _fallback() -> None:  # pragma: no cover - other numpy layouts
    log_once(log, logging.INFO, "numpy.linalg._umath_linalg not usable: using numpy.linalg's public functions (slower)")


def solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """M^-1 b for a square float64 M and a vector b; NaN entries where M is singular."""
    if not _FAST:  # pragma: no cover
        _fallback()
        try:
            return np.linalg.solve(M, b)
        except np.linalg.LinAlgError:
            return np.full(len(b), np.nan)
    with np.errstate(invalid="ignore"):
        return _solve1(M, b, signature="dd->d")


def svd_full(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Singular values and the full V^T of a float64 matrix, as `np.linalg.svd(J, full_matrices=True)`."""
    if not _FAST:  # pragma: no cover
        _fallback()
        _, s, vt = np.linalg.svd(J, full_matrices=True)
        return s, vt
    _u, s, vt = _svd_full(J, signature="d->ddd")
    return s, vt


def det(M: np.ndarray) -> float:
    """det(M) of a square float64 matrix, as `np.linalg.det`."""
    if not _FAST:  # pragma: no cover
        _fallback()
        return float(np.linalg.det(M))
    return float(_det(M, signature="d->d"))


def null_vector(J: np.ndarray, rank_tol: float) -> tuple[np.ndarray, bool]:
    """Unit vector spanning ker J (J is n x (n+1)) and whether J is numerically rank deficient (smallest singular
    value <= rank_tol * max(1, largest); then the kernel is at least 2-D and the vector arbitrary)."""
    s, vt = svd_full(J)
    smax = s[0] if s.size else 0.0
    return vt[-1].copy(), bool(s.size == 0 or s[-1] <= rank_tol * max(1.0, smax))
