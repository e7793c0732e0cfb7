"""Ctrl-C in this process, neither lost nor arriving half-way through a step that must be whole.

Python's SIGINT handler raises ``KeyboardInterrupt`` in the main thread, at the next bytecode it
runs. Three things can go wrong with that, and each has its remedy here:

- :func:`kept`: when that bytecode is in a Python function that C code calls back through
  ctypes, ctypes prints the exception as "Exception ignored on calling ctypes callback
  function" and the C code goes on: the Ctrl-C is lost. llvmlite calls such a function each
  time numba compiles a function into its on-disk cache, so a Ctrl-C during a compile (seconds
  of LLVM's C code, with a callback at the end) was lost often enough to let a study run to its
  end. The block notes every Ctrl-C and raises, as it ends, one that was swallowed.
- :func:`held`: a few statements that must happen together (a batch file written and its runs
  counted) get a Ctrl-C after they are done, not between them.
- :func:`wait` and :func:`result_of`: :mod:`concurrent.futures` is not safe against a
  KeyboardInterrupt (the signal module's documentation says so of most of the standard
  library): one raised between a lock's acquire and the ``with`` that would release it leaves
  the lock held, and the pool's manager thread then waits for it for ever (seen: a second
  Ctrl-C sent as the runner began to wait for its workers hung the runner). These two wait in
  steps of :data:`POLL` seconds, each with Ctrl-C held, so the KeyboardInterrupt is raised
  between two steps, outside :mod:`concurrent.futures`.

All act in the main thread under a SIGINT handler that raises (Python's default one, or
another callable); elsewhere (a worker that ignores SIGINT, another thread) the code runs as it
is.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from concurrent import futures
from concurrent.futures import ALL_COMPLETED, FIRST_COMPLETED, Future

__all__ = ["kept", "held", "wait", "result_of", "POLL"]

#: How often :func:`wait` looks for a Ctrl-C, in seconds.
POLL = 0.1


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


def wait(fs: Iterable[Future], timeout: float | None = None,
         return_when: str = FIRST_COMPLETED) -> tuple[set[Future], set[Future]]:
    """:func:`concurrent.futures.wait` (``FIRST_COMPLETED`` or ``ALL_COMPLETED``), in steps of
    :data:`POLL` seconds each taken with Ctrl-C :func:`held`: a Ctrl-C raises
    ``KeyboardInterrupt`` here, within a step of arriving."""
    if return_when not in (FIRST_COMPLETED, ALL_COMPLETED):
        raise ValueError(f"return_when: expected {FIRST_COMPLETED} or {ALL_COMPLETED}, "
                         f"got {return_when!r}")
    fs = set(fs)
    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        step = POLL if deadline is None else min(POLL, max(0.0, deadline - time.monotonic()))
        with held():
            done, not_done = futures.wait(fs, step, return_when)
        if not not_done or (done and return_when == FIRST_COMPLETED) or (
                deadline is not None and time.monotonic() >= deadline):
            return done, not_done


def result_of(future: Future):
    """``future.result()``, waited for by :func:`wait`."""
    wait([future], return_when=ALL_COMPLETED)
    with held():
        return future.result()
