"""The package's one kind of worker pool: a :class:`concurrent.futures.ProcessPoolExecutor`
whose processes are forked by multiprocessing's fork server (spawned where there is none).

The study runner computes batches on it, the study store recomputes traces on it and the
report draws its figures on it. What every worker does first (:func:`_start_worker`):

- it ignores SIGINT: Ctrl-C reaches every process of the terminal's process group, and the
  parent is the one that stops the pool (``shutdown(cancel_futures=True)``); a Ctrl-C that
  arrives before this line runs ends that worker, and the parent sees a broken pool;
- it ends when its parent does, watching the parent's sentinel
  (:func:`multiprocessing.parent_process`) and then raising SIGTERM on itself: a worker whose
  parent was killed (``kill -9``) does not go on computing, nor wait forever for work that will
  never come.

The pool (:class:`WorkerPool`) starts all its workers at once, from a thread of its own, so
that the caller goes on (reading runs, loading kernels) while the fork server forks them, and
so that no Ctrl-C lands in the middle of starting one: Python raises KeyboardInterrupt in the
main thread only, and a worker whose start was cut there would start after its parent had
gone, find the pool's semaphores unlinked and print a traceback. The caller's submits, and
the shutdown, first wait for that thread, and run with a Ctrl-C held until they are done
(:func:`frozenlab._ctrl_c.held`: a KeyboardInterrupt raised inside :mod:`concurrent.futures`
can leave one of its locks held; waits go through :func:`frozenlab._ctrl_c.wait` for the same
reason). :meth:`WorkerPool.terminate` ends the workers at once.

The fork server is started once per process, with SIGINT blocked (:func:`_start_fork_server`)
and the modules of the first pool's ``preload`` imported in it; later pools fork from the same
server (their ``preload`` is then imported by each worker on first use). Like every
multiprocessing start method but fork, a worker imports the caller's ``__main__`` again, so a
script that makes a pool needs the usual ``if __name__ == "__main__":`` guard.
"""

from __future__ import annotations

import multiprocessing
import signal
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from ._ctrl_c import held

__all__ = ["process_pool", "WorkerPool"]


def process_pool(workers: int, *, preload: Iterable[str] = (),
                 initializer: Callable[[], object] | None = None) -> WorkerPool:
    """A pool of ``workers`` processes, being started; ``preload`` names modules the fork
    server imports before it forks the first worker, ``initializer`` runs in each worker after
    :func:`_start_worker`'s set-up."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(preload))
        _start_fork_server()
    else:  # Windows, macOS builds without it
        context = multiprocessing.get_context("spawn")
    return WorkerPool(workers, context, initializer)


class WorkerPool(ProcessPoolExecutor):
    """A :class:`~concurrent.futures.ProcessPoolExecutor` that starts its ``workers``
    processes at once, from a thread (see the module's docstring)."""

    def __init__(self, workers: int, context, initializer: Callable[[], object] | None):
        self._children_before = set(multiprocessing.active_children())
        super().__init__(max_workers=workers, mp_context=context,
                         initializer=_start_worker, initargs=(initializer,))
        self._starting = threading.Thread(target=self._start, args=(workers,), daemon=True,
                                          name="frozenlab-pool-start")
        self._starting.start()

    def _start(self, workers: int) -> None:
        try:
            for _ in range(workers):  # each submit starts a worker while none is idle
                super().submit(int)
        except (BrokenProcessPool, RuntimeError, OSError, EOFError):
            pass  # the pool broke or was shut down: the caller's next submit says so

    def submit(self, fn, /, *args, **kwargs) -> Future:
        self._starting.join()  # which submits through the base class
        with held():
            return super().submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """The base class's shutdown, with a Ctrl-C held until it is done: with ``wait``, the
        jobs running (and the workers still starting) finish first."""
        self._starting.join()
        with held():
            super().shutdown(wait=wait, cancel_futures=cancel_futures)

    def terminate(self) -> None:
        """End the workers now (``Process.terminate``: what they compute is dropped) and
        wait for the pool to see them gone. A Ctrl-C in the main thread is ignored for that
        moment, which is short: nothing waits for a worker's work."""
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            self._starting.join()
            for child in set(multiprocessing.active_children()) - self._children_before:
                child.terminate()
            super().shutdown(wait=True, cancel_futures=True)
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)


def _start_fork_server() -> None:
    """Start multiprocessing's fork server now (if it is not running), with SIGINT blocked in
    the thread that starts it, so that the server and the workers it forks begin with SIGINT
    blocked. The server ignores SIGINT itself only once it has imported its ``preload``
    (matplotlib, about a second): a Ctrl-C in that second would otherwise end it with a
    traceback on the terminal beside frozenlab's one line. A SIGINT meant for this process is
    still delivered, to another thread or here once the mask is restored."""
    from multiprocessing import forkserver, resource_tracker

    # The resource tracker first: starting it unblocks SIGINT (it blocks and then unblocks
    # the signals it ignores), which would undo the mask below.
    resource_tracker.ensure_running()
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        forkserver.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def _start_worker(initializer: Callable[[], object] | None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked by the fork server's
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_end_with, args=(parent,), daemon=True,
                         name="frozenlab-parent-watch").start()
    if initializer is not None:
        initializer()


def _end_with(parent) -> None:
    """Wait for ``parent`` to end, then end this worker with SIGTERM, whose default action ends
    the process (no worker of the package handles it): nothing it computes after that could be
    delivered."""
    parent.join()
    signal.raise_signal(signal.SIGTERM)
