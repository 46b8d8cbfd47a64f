"""Logging shared by every layer: the package's loggers, and a message logged once per process.

Every module logs to ``logging.getLogger(__name__)`` (so under ``tippe_bif``); nothing is configured at import
(the package logger only gets the library's customary NullHandler); the command line's ``-v``/``-vv`` turns on
INFO/DEBUG on stderr.  A fast path that falls back to a slower one (numpy's private LAPACK gufuncs, the run-time C
compiler of the averaged field, a CasADi Function that does not expand to SX) says so once per process with
`log_once`, not once per call.  This module imports nothing of the package, so every layer may use it.
"""

from __future__ import annotations

import logging
import threading

_seen: set[tuple[str, str]] = set()
_lock = threading.Lock()


def log_once(logger: logging.Logger, level: int, msg: str, *args: object) -> None:
    """logger.log(level, msg, *args) the first time this logger is given this message in the process."""
    key = (logger.name, msg % args if args else msg)
    with _lock:
        if key in _seen:
            return
        _seen.add(key)
    logger.log(level, msg, *args)


_cli_handler: logging.Handler | None = None


def configure_cli_logging(verbosity: int) -> None:
    """The command line's logging: WARNING and above by default, INFO with -v, DEBUG with -vv, on stderr.
    Called again (the command line run in-process several times), it replaces its own handler."""
    global _cli_handler
    level = logging.WARNING if verbosity <= 0 else logging.INFO if verbosity == 1 else logging.DEBUG
    package = logging.getLogger("tippe_bif")
    if _cli_handler is not None:
        package.removeHandler(_cli_handler)
    _cli_handler = logging.StreamHandler()  # sys.stderr as it is now (pytest's capture, a redirected stream)
    _cli_handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    package.addHandler(_cli_handler)
    package.setLevel(level)
