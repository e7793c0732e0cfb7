"""Ctrl-C in this process, raised only where it is safe: the signal module's advice, a handler
that does not raise, here one that holds the Ctrl-C until a block is done (:func:`held`).

Python's own SIGINT handler raises ``KeyboardInterrupt`` in the main thread at the next bytecode
it runs, which goes wrong in three places of the package, each run under :func:`held`:

- importing and compiling the kernels (``train()``'s import of them and its first kernel call,
  the report's chain powers): llvmlite calls Python from C as numba caches what it compiled,
  and an exception raised in that call is printed by ctypes and dropped; one raised during an
  import can land in importlib's module-lock callback, printed as ignored and dropped too. Both
  lost a Ctrl-C (seen: a study that ran to its end);
- :mod:`concurrent.futures`: one raised between a lock's acquire and the ``with`` that would
  release it leaves the lock held, and the pool's manager thread then waits for it for ever
  (seen: a second Ctrl-C hung the runner). :func:`wait` and :func:`result_of` wait in steps of
  :data:`POLL` seconds, each held, so the Ctrl-C comes between steps;
- a few statements that must happen together (a batch file written and its runs counted).

This acts in the main thread under a SIGINT handler that raises (Python's default one, or
another callable); elsewhere (a worker that ignores SIGINT, another thread) the code runs as it
is.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Iterable, Iterator
from concurrent import futures
from concurrent.futures import ALL_COMPLETED, FIRST_COMPLETED, Future

__all__ = ["held", "wait", "result_of", "POLL"]

#: How often :func:`wait` looks for a Ctrl-C, in seconds.
POLL = 0.1


def _handler():
    """The SIGINT handler to wrap, or None when there is nothing to wrap here."""
    if threading.current_thread() is not threading.main_thread():
        return None
    handler = signal.getsignal(signal.SIGINT)
    return handler if callable(handler) else None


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
