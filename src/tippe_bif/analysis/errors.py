"""The analysis layer's one error type (`AnalysisError`): an analysis that cannot be done, or that failed.

Raised for inputs the analysis cannot use (a bad window or range, an unknown state or axis, a law without the
structure asked for: no Jellett integral, no end state), for a locus or continuation that cannot start, and for a
computation that failed where it must not fail silently (a locus point off the curve, no nutation period
found).  It is a ValueError and a RuntimeError, the two builtins it replaced, so callers' ``except`` clauses keep
working; ``key`` names the argument to change ("window", "vary", "lam_range", "tilt", ...) where there is one.
"""

from __future__ import annotations

from tippe_bif.errors import KeyedError


class AnalysisError(KeyedError, ValueError, RuntimeError):
    """An analysis cannot be done for its inputs, or its computation failed; ``key`` names the argument."""


__all__ = ["AnalysisError"]
