"""Shared fixtures and helpers.

- ``display``: an X display for the tkinter tests. It uses ``$DISPLAY`` if set, else starts one
  Xvfb for the session (on a free display number). Without either it skips, unless ``$CI`` is
  set, where a missing display is a failure.
- ``skip_or_fail(reason)``: skip a test whose tool is missing, or fail it when ``$CI`` is set.
- ``frozenlab_cmd(*args)``: the argv of ``python -m frozenlab ARGS`` for a subprocess.
- ``one_line_error(err)``: assert ``err`` is one ``frozenlab: error: ...`` line, no traceback.
- ``write_study(directory, text, name)``: a study file written to a directory.
- ``finished_study(directory, text)``: a study run by ``frozenlab run`` into a results directory.
- ``snapshot(directory)``: every file and folder under a directory, with each file's hash and
  mtime, to assert that a refused command wrote nothing.
- ``assert_same_bits(a, b)``: two :class:`~frozenlab.training.TrainingResult` with the same Q
  table and per-episode arrays, bit for bit.
- ``assert_same_runs(out, ref, run_ids)``: two study directories holding the same runs: Q
  tables, binned curves and stored traces bit for bit, configs and summaries (timings aside)
  equal.

The helpers are session-scoped fixtures that return functions, so module-scoped fixtures can use
them too.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import textwrap
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pytest


# --------------------------------------------------------------------------- skip, or fail in CI
def _skip_or_fail(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI is set, so this test must run)")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def skip_or_fail():
    """``skip_or_fail(reason)``: skip, or under ``$CI`` fail, a test that cannot run here."""
    return _skip_or_fail


# --------------------------------------------------------------------------- the X display
@pytest.fixture(scope="session")
def _xvfb():
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    exe = shutil.which("Xvfb")
    if exe is None:
        _skip_or_fail("no DISPLAY and no Xvfb on PATH (Debian: apt-get install xvfb)")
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
        _skip_or_fail("Xvfb did not start")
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
        _skip_or_fail(f"cannot open a tkinter window on {_xvfb}: {exc}")
    root.destroy()
    return _xvfb


# --------------------------------------------------------------------------- the command line
def _frozenlab_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "frozenlab", *args]


def _one_line_error(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("frozenlab: error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="session")
def frozenlab_cmd():
    """``frozenlab_cmd(*args)``: the argv that runs ``python -m frozenlab ARGS``."""
    return _frozenlab_cmd


@pytest.fixture(scope="session")
def one_line_error():
    """``one_line_error(err)``: assert stderr is exactly one ``frozenlab: error: ...`` line with
    no traceback, and return that line."""
    return _one_line_error


# --------------------------------------------------------------------------- files
def _write_study(directory: Path, text: str, name: str = "study.toml") -> Path:
    path = Path(directory) / name
    path.write_text(text)
    return path


def _snapshot(directory: Path) -> dict:
    directory = Path(directory)
    return {str(p.relative_to(directory)):
            (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns) if p.is_file()
            else None
            for p in sorted(directory.rglob("*"))}


@pytest.fixture(scope="session")
def write_study():
    """``write_study(directory, text, name="study.toml")``: write a study file, return its path."""
    return _write_study


def _finished_study(directory: Path, text: str) -> Path:
    path = _write_study(directory, textwrap.dedent(text))
    out = Path(directory) / "study"
    done = subprocess.run(_frozenlab_cmd("run", str(path), "--out", str(out), "--workers", "1",
                                         "--quiet"), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="session")
def finished_study():
    """``finished_study(directory, text)``: write the study ``text`` (dedented) to
    ``directory/study.toml``, run it with ``frozenlab run`` in a subprocess into
    ``directory/study`` and return that results directory."""
    return _finished_study


@pytest.fixture(scope="session")
def snapshot():
    """``snapshot(directory)``: {relative path: (sha256, mtime_ns) for a file, None for a folder}
    of everything under ``directory``."""
    return _snapshot


# --------------------------------------------------------------------------- the same bits
RESULT_ARRAYS = ("q", "outcomes", "lengths", "returns", "greedy_lengths", "greedy_success",
                 "alpha_means", "epsilons", "alphas")


def _same_array(a, b, what: str) -> None:
    if a is None or b is None:
        assert a is None and b is None, f"{what}: one is None"
        return
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape, (what, a.dtype, a.shape, b.dtype, b.shape)
    assert a.tobytes() == b.tobytes(), f"{what}: different bits"


def _assert_same_bits(a, b, names: Iterable[str] = RESULT_ARRAYS) -> None:
    for name in names:
        _same_array(getattr(a, name), getattr(b, name), name)


def _assert_same_runs(out: Path, ref: Path, run_ids: Iterable[str]) -> None:
    from frozenlab.study.store import StoreReader

    timing = ("elapsed_seconds", "steps_per_second")
    reader = StoreReader()
    for rid in run_ids:
        a, b = reader.record(out, rid), reader.record(ref, rid)
        _same_array(a["q"], b["q"], f"run {rid}: Q")
        for group in ("curves", "trace"):
            assert (a[group] is None) == (b[group] is None), f"run {rid}: {group} kept in one"
            for name in a[group] or ():
                _same_array(a[group][name], b[group][name], f"run {rid}: {group}.{name}")
        assert a["config"] == b["config"], f"run {rid}: config differs"
        assert {k: v for k, v in a["summary"].items() if k not in timing} == \
            {k: v for k, v in b["summary"].items() if k not in timing}, f"run {rid}: summary"


@pytest.fixture(scope="session")
def assert_same_bits():
    """``assert_same_bits(a, b, names=RESULT_ARRAYS)``: two training results whose Q table and
    per-episode arrays (dtype, shape and bytes) are identical."""
    return _assert_same_bits


@pytest.fixture(scope="session")
def assert_same_runs():
    """``assert_same_runs(out, ref, run_ids)``: each run's stored Q table, binned curves and trace
    (if kept) in study directory ``out`` equal those in ``ref`` bit for bit, and its config and
    summary (but the timings) too."""
    return _assert_same_runs
