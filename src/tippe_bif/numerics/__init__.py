"""Continuation core: pseudo-arclength tracing of F(x) = 0, F: R^(n+1) -> R^n given as
CasADi Functions, with special-point location (LP, BP, user labels, EP) and discovery
of all components of an implicit curve f(x, y) = 0 in a 2-D window.

Knows nothing about tops; depends only on casadi and numpy; what it cannot use or start from raises
`NumericsError`. The hot loops make one in-place CasADi call per Newton iteration and per point
(`problem.ContinuationProblem`), with kernels (`kernels`, the CasADi Functions it evaluates) shared by problems
that differ in a parameter.
"""

from .branch import STOP_REASONS, Branch, BranchPoints, SpecialPoint, StopReason
from .curves import DEFAULT_CURVE_SETTINGS, find_curve_components, find_curve_seeds
from .errors import NumericsError
from .problem import ContinuationProblem
from .tracer import ContinuationSettings, continue_branch

__all__ = [
    "Branch",
    "BranchPoints",
    "ContinuationProblem",
    "ContinuationSettings",
    "NumericsError",
    "SpecialPoint",
    "STOP_REASONS",
    "StopReason",
    "continue_branch",
    "DEFAULT_CURVE_SETTINGS",
    "find_curve_components",
    "find_curve_seeds",
]
