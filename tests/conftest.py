"""Fixtures: an X display for the tkinter tests (``display``). It uses ``$DISPLAY`` if set, else
starts one Xvfb for the session (on a free display number). Without either it skips, unless
``$CI`` is set, where a missing display is a failure. The plain helpers are in helpers.py.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest

from helpers import skip_or_fail


# --------------------------------------------------------------------------- the X display
@pytest.fixture(scope="session")
def _xvfb():
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    exe = shutil.which("Xvfb")
    if exe is None:
        skip_or_fail("no DISPLAY and no Xvfb on PATH (Debian: apt-get install xvfb)")
    # -displayfd: Xvfb picks a free display number and writes it to the pipe when ready.
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen(
        [exe, "-displayfd", str(write_fd), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        number = pipe.readline().strip()
    if not number:
        proc.kill()
        proc.wait()
        skip_or_fail("Xvfb did not start")
    display = f":{number}"
    os.environ["DISPLAY"] = display
    try:
        yield display
    finally:
        del os.environ["DISPLAY"]
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def display(_xvfb):
    """An X display name that tkinter can open."""
    import tkinter

    try:
        root = tkinter.Tk()
    except tkinter.TclError as exc:
        skip_or_fail(f"cannot open a tkinter window on {_xvfb}: {exc}")
    root.destroy()
    return _xvfb
