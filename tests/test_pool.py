"""The package's worker pool (``frozenlab._pool``): workers leave Ctrl-C to their parent and
end when their parent is killed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import CancelledError

import pytest

from frozenlab._pool import process_pool
from helpers import default_sigint


def _signal_handler() -> str:
    return str(signal.getsignal(signal.SIGINT))


def test_a_worker_ignores_ctrl_c_and_runs_its_initializer():
    with process_pool(1) as pool:
        assert pool.submit(_signal_handler).result() == str(signal.SIG_IGN)


def _sigint_blocked() -> bool:
    return signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, set())


def test_a_worker_has_sigint_ignored_not_blocked():
    with process_pool(1) as pool:
        assert pool.submit(_sigint_blocked).result() is False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_fork_server_cannot_be_interrupted_while_it_imports(tmp_path):
    """A Ctrl-C while the fork server imports its preload (matplotlib for the report, about a
    second) ended it with a traceback on the terminal: the server starts with SIGINT blocked,
    seen here in /proc while it is still importing a module that takes a second, before it
    ignores SIGINT itself. The parent's own SIGINT mask is as it was."""
    (tmp_path / "slow_import.py").write_text("import time\ntime.sleep(1.5)\n")
    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent("""
        import os, signal
        from frozenlab._pool import process_pool

        if __name__ == "__main__":
            pool = process_pool(1, preload=["slow_import"])
            me = os.getpid()
            kids = []
            for task in os.listdir(f"/proc/{me}/task"):
                with open(f"/proc/{me}/task/{task}/children") as fh:
                    kids += fh.read().split()
            for pid in kids:
                with open(f"/proc/{pid}/cmdline") as fh:
                    if "multiprocessing.forkserver" not in fh.read():
                        continue
                with open(f"/proc/{pid}/status") as fh:
                    status = dict(line.split(":", 1) for line in fh if ":" in line)
                print(int(status["SigBlk"], 16) & 2, int(status["SigIgn"], 16) & 2)
            print(signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, set()))
            pool.shutdown()
    """))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path),
                                                        os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120, env=env, cwd=tmp_path, preexec_fn=default_sigint)
    assert done.returncode == 0, done.stderr
    # the server: SIGINT blocked (2), not yet ignored (0: still importing); the parent: unblocked
    assert done.stdout.split("\n") == ["2 0", "False", ""]


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_bad_worker_counts_are_refused(workers):
    with pytest.raises(ValueError, match="workers: expected an integer >= 1"):
        process_pool(workers)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"  # a zombie has ended
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_worker_ends_when_its_parent_is_killed(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent("""
        import os, sys, time
        from frozenlab._pool import process_pool

        def busy():
            time.sleep(60)

        if __name__ == "__main__":
            pool = process_pool(1)
            pool.submit(os.getpid).result()
            print(pool.submit(os.getpid).result(), flush=True)
            pool.submit(busy)
            time.sleep(60)
    """))
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    worker = -1
    try:
        assert parent.stdout is not None
        worker = int(parent.stdout.readline())
        assert _alive(worker)
        parent.send_signal(signal.SIGKILL)
        parent.wait(30)
        deadline = time.monotonic() + 10
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(worker), "the worker outlived its killed parent"
    finally:
        parent.kill()
        parent.wait(30)
        if worker > 0 and _alive(worker):
            os.kill(worker, signal.SIGKILL)


def test_the_workers_are_started_when_the_pool_is_made():
    """Every worker starts from the pool's own thread, before any job of the caller's runs (so
    that no Ctrl-C of the main thread cuts a start short): after the first job both workers
    are there, and the jobs ran on them."""
    import multiprocessing

    before = set(multiprocessing.active_children())
    with process_pool(2) as pool:
        pids = {pool.submit(os.getpid).result()}
        pids |= {pool.submit(os.getpid).result() for _ in range(8)}
        workers = set(multiprocessing.active_children()) - before
        assert len(workers) == 2 and pids <= {w.pid for w in workers}


def _sleep(seconds: float) -> None:
    time.sleep(seconds)


def test_terminate_ends_the_workers_at_once_and_the_jobs_fail():
    import multiprocessing
    from concurrent.futures.process import BrokenProcessPool

    before = set(multiprocessing.active_children())
    handler = signal.getsignal(signal.SIGINT)
    pool = process_pool(2)
    jobs = [pool.submit(_sleep, 60) for _ in range(3)]
    time.sleep(0.5)  # two of them running
    started = time.monotonic()
    pool.terminate()
    assert time.monotonic() - started < 10  # not the minute a job takes
    assert set(multiprocessing.active_children()) - before == set()
    for job in jobs:
        with pytest.raises((BrokenProcessPool, CancelledError)):
            job.result(timeout=10)
    assert signal.getsignal(signal.SIGINT) is handler  # Ctrl-C as it was
