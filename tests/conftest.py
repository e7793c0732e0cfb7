"""Shared fixtures: an X display for the tkinter tests.

``display`` uses ``$DISPLAY`` if set, else starts one Xvfb for the session (on a free display
number). Without either it skips, unless ``$CI`` is set, where a missing display is a failure.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest


def _no_display(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI is set, so the display tests must run)")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def _xvfb():
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    exe = shutil.which("Xvfb")
    if exe is None:
        _no_display("no DISPLAY and no Xvfb on PATH (Debian: apt-get install xvfb)")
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
        _no_display("Xvfb did not start")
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
        _no_display(f"cannot open a tkinter window on {_xvfb}: {exc}")
    root.destroy()
    return _xvfb
