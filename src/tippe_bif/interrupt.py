"""Ctrl-C that always stops: a SIGINT handler that also leaves a mark, and the checks that read it.

Python delivers SIGINT by raising KeyboardInterrupt wherever the interpreter happens to be.  Inside a
CasADi call (a numpy conversion of a DM, a callback) that exception is turned into a ``SystemError`` or
a ``RuntimeError``, which the numerics rightly catch as "this step failed" and carry on: the run then
ignores Ctrl-C.  So the handler here does two things: it raises KeyboardInterrupt as usual *and* sets a
flag.  Long loops call `check_interrupt()` once per step (a Newton step, an integrator chunk, a scan
point), and code that turns exceptions into results asks `interrupt_pending()` first, so an interrupt
swallowed by a library surfaces as a KeyboardInterrupt within one step.

The handler is installed by the command line and, at import of ``tippe_bif``, in place of Python's
default handler only (a handler of the user's own is left alone).  This module imports nothing of the
package, so every layer may use it.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType

_pending = threading.Event()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _pending.set()
    raise KeyboardInterrupt


def install() -> None:
    """Use our handler for SIGINT (main thread only; elsewhere Python forbids it and nothing is done)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_sigint)


def install_if_default() -> None:
    """Install the handler only where SIGINT still has Python's default handler."""
    if threading.current_thread() is threading.main_thread():
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            signal.signal(signal.SIGINT, _on_sigint)


def interrupt_pending() -> bool:
    """True if a SIGINT arrived that has not yet been acted on by `check_interrupt` or `clear`."""
    return _pending.is_set()


def check_interrupt() -> None:
    """Raise KeyboardInterrupt (once) if a SIGINT arrived since the last check."""
    if _pending.is_set():
        _pending.clear()
        raise KeyboardInterrupt


def clear() -> None:
    """Forget a pending interrupt (after it has been reported)."""
    _pending.clear()
