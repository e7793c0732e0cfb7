"""The package's worker pool (``frozenlab._pool``): workers leave Ctrl-C to their parent and
end when their parent is killed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from frozenlab._pool import process_pool


def _signal_handler() -> str:
    return str(signal.getsignal(signal.SIGINT))


def test_a_worker_ignores_ctrl_c_and_runs_its_initializer():
    with process_pool(1) as pool:
        assert pool.submit(_signal_handler).result() == str(signal.SIG_IGN)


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
