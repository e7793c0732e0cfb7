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
from concurrent.futures import ProcessPoolExecutor

__all__ = ["process_pool"]


def process_pool(workers: int, *, preload: Iterable[str] = (),
                 initializer: Callable[[], object] | None = None) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes; ``preload`` names modules the fork server imports
    before it forks the first worker, ``initializer`` runs in each worker after
    :func:`_start_worker`'s set-up."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(preload))
        _start_fork_server()
    else:  # Windows, macOS builds without it
        context = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=_start_worker, initargs=(initializer,))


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
