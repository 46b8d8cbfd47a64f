"""The continuation core's one error type: a problem, setting or start point it cannot use (`NumericsError`).

A ValueError, keyed (`tippe_bif.errors.KeyedError`) by the argument to blame where there is one: "F", "scale",
"bounds", "parameters", "test_functions", "start" (a start point outside the window, where F is undefined, or
that Newton cannot correct onto F = 0), a setting's name ("min_step", "max_angle", ...).  Wrong types stay
TypeError.
"""

from __future__ import annotations

from tippe_bif.errors import KeyedError


class NumericsError(KeyedError, ValueError):
    """The continuation core cannot use its input, or cannot start from it; ``key`` names the argument."""


__all__ = ["NumericsError"]
