"""Plain helpers the tests import (``from helpers import ...``; pytest puts this folder on the
path):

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
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import textwrap
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pytest


def skip_or_fail(reason: str):
    """Skip a test that cannot run here, or under ``$CI`` fail it."""
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI is set, so this test must run)")
    pytest.skip(reason)


# --------------------------------------------------------------------------- the command line
def frozenlab_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "frozenlab", *args]


def default_sigint() -> None:
    """``preexec_fn`` of a child a test sends SIGINT, as a terminal's Ctrl-C would: SIGINT at
    its default action. A child inherits an ignored SIGINT (a background job of a shell without
    job control, as a test run started with ``&`` is) and Python then installs no
    KeyboardInterrupt for it, so without this the Ctrl-C tests would test nothing there."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def one_line_error(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("frozenlab: error: ") and "Traceback" not in err, err
    return lines[0]


# --------------------------------------------------------------------------- files
def write_study(directory: Path, text: str, name: str = "study.toml") -> Path:
    path = Path(directory) / name
    path.write_text(text)
    return path


def snapshot(directory: Path) -> dict:
    directory = Path(directory)
    return {str(p.relative_to(directory)):
            (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns) if p.is_file()
            else None
            for p in sorted(directory.rglob("*"))}


def finished_study(directory: Path, text: str) -> Path:
    path = write_study(directory, textwrap.dedent(text))
    out = Path(directory) / "study"
    done = subprocess.run(frozenlab_cmd("run", str(path), "--out", str(out), "--workers", "1",
                                         "--quiet"), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return out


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


def assert_same_bits(a, b, names: Iterable[str] = RESULT_ARRAYS) -> None:
    for name in names:
        _same_array(getattr(a, name), getattr(b, name), name)


def assert_same_runs(out: Path, ref: Path, run_ids: Iterable[str]) -> None:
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
