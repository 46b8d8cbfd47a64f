"""Progress bars of long API calls: ``tqdm.auto`` (a widget in Jupyter, a text bar on a terminal), or nothing.

`progress_bar(total, desc, progress)` is used by the calls that take seconds to minutes (`tippe_bif.outcome_grid`,
`tippe_bif.outcome`).  ``progress``: True shows a bar, False never; None (the default) shows one only inside a
Jupyter kernel, so that scripts, tests and the study runner's worker processes stay quiet (the CLI has its own
bar); the environment variable TIPPE_BIF_PROGRESS=0 (or 1) overrides the default.
"""

from __future__ import annotations

import os
import sys
from typing import Any

ENV = "TIPPE_BIF_PROGRESS"


def wanted(progress: bool | None) -> bool:
    """Whether a call asked for `progress` should show a bar (see the module docstring)."""
    if progress is not None:
        return bool(progress)
    env = os.environ.get(ENV, "").strip().lower()
    if env in ("0", "false", "no", "off"):
        return False
    if env in ("1", "true", "yes", "on"):
        return True
    shell = getattr(sys.modules.get("IPython"), "get_ipython", lambda: None)()
    return shell is not None and getattr(shell, "kernel", None) is not None


class _Silent:
    def update(self, n: float = 1) -> None:
        return None

    def set_postfix_str(self, text: str) -> None:
        return None

    def close(self) -> None:
        return None

    def __enter__(self) -> _Silent:
        return self

    def __exit__(self, *exc: Any) -> None:
        return None


def progress_bar(total: float, desc: str, progress: bool | None = None, unit: str = "it") -> Any:
    """A tqdm.auto bar (context manager with update/close) if `progress` says so, else a silent stand-in."""
    if not wanted(progress):
        return _Silent()
    from tqdm.auto import tqdm

    fmt = "{l_bar}{bar}| {n:.3g}/{total:.3g} {unit} [{elapsed}<{remaining}]" if unit != "it" else None
    # leave: the finished bar stays (its final count is drawn on close, however fast the last updates came)
    return tqdm(total=total, desc=desc, unit=unit, leave=True, bar_format=fmt, file=sys.stderr)
