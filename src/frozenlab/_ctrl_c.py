"""Ctrl-C in this process, neither lost nor arriving half-way through a step that must be whole.

Python's SIGINT handler raises ``KeyboardInterrupt`` in the main thread, at the next bytecode it
runs. Two things can go wrong with that, and each has its block here:

- :func:`kept`: when that bytecode is in a Python function that C code calls back through
  ctypes, ctypes prints the exception as "Exception ignored on calling ctypes callback
  function" and the C code goes on: the Ctrl-C is lost. llvmlite calls such a function each
  time numba compiles a function into its on-disk cache, so a Ctrl-C during a compile (seconds
  of LLVM's C code, with a callback at the end) was lost often enough to let a study run to its
  end. The block notes every Ctrl-C and raises, as it ends, one that was swallowed.
- :func:`held`: a few statements that must happen together (a batch file written and its runs
  counted) get a Ctrl-C after they are done, not between them.

Both act in the main thread under a SIGINT handler that raises (Python's default one, or
another callable); elsewhere (a worker that ignores SIGINT, another thread) the block runs as
it is.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator

__all__ = ["kept", "held"]


def _handler():
    """The SIGINT handler to wrap, or None when there is nothing to wrap here."""
    if threading.current_thread() is not threading.main_thread():
        return None
    handler = signal.getsignal(signal.SIGINT)
    return handler if callable(handler) else None


@contextlib.contextmanager
def kept() -> Iterator[None]:
    """Run the block with a Ctrl-C that C code swallows raised again as the block ends (and
    ctypes's report of it left out): a Ctrl-C that was not swallowed propagates as it always
    does, from where it arrived."""
    previous = _handler()
    if previous is None:
        yield
        return
    noted: list[int] = []

    def note(signum, frame):
        noted.append(signum)
        previous(signum, frame)

    report = sys.unraisablehook

    def quiet(unraisable) -> None:
        if not (noted and isinstance(unraisable.exc_value, KeyboardInterrupt)):
            report(unraisable)

    signal.signal(signal.SIGINT, note)
    sys.unraisablehook = quiet
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.unraisablehook = report
    if noted:  # the block ended normally after a Ctrl-C: something swallowed it
        raise KeyboardInterrupt


@contextlib.contextmanager
def held() -> Iterator[None]:
    """Hold a Ctrl-C that arrives in the block until the block is done, then hand it to the
    handler that was there (which raises it)."""
    previous = _handler()
    if previous is None:
        yield
        return
    signals: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, _frame: signals.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if signals:
        previous(signal.SIGINT, None)
