"""Ctrl-C that always stops: a SIGINT handler that also leaves a mark, and the checks that read it.

Python delivers SIGINT by raising KeyboardInterrupt wherever the interpreter happens to be.  Inside a
CasADi call (a numpy conversion of a DM, a callback) that exception is turned into a ``SystemError`` or
a ``RuntimeError``, which the numerics rightly catch as "this step failed" and carry on: the run then
ignores Ctrl-C.  So the handler here does two things: it raises KeyboardInterrupt as usual *and* sets a
flag.  Long loops call `check_interrupt()` once per step (a Newton step, an integrator chunk, a scan
point), and code that turns exceptions into results asks `interrupt_pending()` first, so an interrupt
swallowed by a library surfaces as a KeyboardInterrupt within one step.

Importing ``tippe_bif`` touches no signal.  The command line installs the handler for the whole run
(`install`).  The long entry points of the Python API run inside `honour_interrupts()`, which installs it for
the call's duration only, and only where SIGINT still has Python's default handler (a handler of the user's
own, or the command line's, is left alone): on the way out it restores the default handler and forgets the
flag, so a Ctrl-C the user caught in their own code cannot break a later call.  This module imports nothing
of the package, so every layer may use it.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

_pending = threading.Event()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _pending.set()
    raise KeyboardInterrupt


def install() -> None:
    """Use our handler for SIGINT (main thread only; elsewhere Python forbids it and nothing is done)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_sigint)


@contextmanager
def honour_interrupts() -> Iterator[None]:
    """Context (and decorator: ``@honour_interrupts()``) of a long API call: Ctrl-C stops it, nothing stays behind.

    Where SIGINT has Python's default handler (main thread only), ours is installed on entry; on exit the default
    handler is back and no flag is left pending.  An interrupt that a library swallowed and no `check_interrupt`
    saw before the call returned is raised as KeyboardInterrupt on the way out rather than lost; so is one that a
    library turned into an error of its own.  Anywhere else
    (the command line's handler, a user's own, a worker thread, a nested call) it does nothing.
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    _pending.clear()
    signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    except Exception as exc:
        # a Ctrl-C that a library turned into another error (CasADi: "... pass a CasADi object to a numpy
        # function") is still a Ctrl-C: the user sees KeyboardInterrupt, with that error as its context
        if _pending.is_set():
            raise KeyboardInterrupt from exc
        raise
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        swallowed = _pending.is_set()
        _pending.clear()
    if swallowed:  # an interrupt swallowed on the way to a normal exit
        raise KeyboardInterrupt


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
