"""The shape of the package's errors: a message and the key it is about, so callers route by key, not by text.

Each layer raises one error type of this shape, a subclass of the builtin it replaced (callers' ``except
ValueError`` keep working):

* model: `tippe_bif.model.parameters.ParameterError` (ValueError), a parameter of the top or a physical quantity
  out of range; ``key`` is the name as the user writes it ("lam", "alpha", "radius", "friction_coefficient", ...);
* numerics: `tippe_bif.numerics.errors.NumericsError` (ValueError), a continuation problem or setting the core
  cannot use, or a start point it cannot correct onto the curve;
* analysis: `tippe_bif.analysis.errors.AnalysisError` (ValueError and RuntimeError), an analysis that cannot be
  done for its inputs (a bad window or range, a law without the structure asked for, a locus that cannot start)
  or whose computation failed (a locus point off the curve).

``str(error)`` and ``error.message`` are the one-line message; ``error.key`` is None where no single input is
to blame.  The errors survive pickling (they cross worker processes) with their key.
"""

from __future__ import annotations


class KeyedError(Exception):
    """An error with its one-line ``message`` and the ``key`` (input name) it is about, or None."""

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.key = key

    def __reduce__(self):  # the default rebuilds from args alone and would lose the key in a worker's result
        return (type(self), (self.message, self.key), self.__dict__)


__all__ = ["KeyedError"]
