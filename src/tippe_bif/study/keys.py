"""Errors that point at a key of the study file, and the helpers of their messages (shared by the sections, the
schema and the loader).

`_KeyError` is raised inside a validator to name a sub-key of the validated value; `physical_error_key` is the one
place that routes an error of the physical top (`tippe_bif.model.physical`) to its key.
"""

from __future__ import annotations

from typing import Any


class _KeyError(ValueError):
    """A ValueError raised inside a validator that points at a sub-key of the validated value.

    `sub` is appended to the location pydantic reports: ".max" (join=".") or "[3]" (join="").
    """

    def __init__(self, sub: str, message: str, join: str = "."):
        super().__init__(message)
        self.sub = sub
        self.join = join
        self.message = message


def physical_error_key(exc: BaseException, prefix: str) -> str:
    """The study key an error of the physical top is about: ``<prefix>.<key>`` with the key the model layer put on
    the error (`tippe_bif.errors.KeyedError.key`, the keyword of top.physical), or the prefix alone when the error
    carries none."""
    key = getattr(exc, "key", None)
    return f"{prefix}.{key}" if key else prefix


def _did_you_mean(word: Any, choices: Any) -> str:
    import difflib

    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    if not close:
        low = {c.lower(): c for c in choices}
        close = difflib.get_close_matches(word.lower(), list(low), n=1, cutoff=0.6)
        close = [low[c] for c in close]
    return f" (did you mean {close[0]!r}?)" if close else ""


def _short(value, limit: int = 60) -> str:
    import reprlib

    r = reprlib.Repr()
    r.maxstring = limit
    r.maxother = limit
    r.maxlevel = 2
    text = r.repr(value)
    return text.replace("\n", " ").replace("\r", " ")


__all__ = ["_KeyError", "_did_you_mean", "_short", "physical_error_key"]
