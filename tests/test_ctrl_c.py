"""A Ctrl-C is neither lost in C code nor raised inside concurrent.futures
(:mod:`frozenlab._ctrl_c`).

Python runs its SIGINT handler at the next bytecode; inside a Python function that C code calls
through ctypes, the KeyboardInterrupt it raises is printed as "Exception ignored on calling
ctypes callback function" and dropped. llvmlite calls such a function while numba compiles a
kernel into its cache: a Ctrl-C then let a study run to its end with status 0 (seen in CI,
with a cold cache). The package runs those calls under ``held``, whose handler raises nothing.
Here a ctypes callback that sends the Ctrl-C itself stands in for the compile, so each test is
deterministic.
"""

from __future__ import annotations

import ctypes
import signal
import sys

import numpy as np
import pytest

from frozenlab import _ctrl_c, train
from frozenlab.cli import main
from frozenlab.model import TabularModel
from frozenlab.study.config import read_study
from frozenlab.study.runner import StudyInterrupted, run_study
from helpers import one_line_error, write_study

_CALLBACK = ctypes.CFUNCTYPE(None)


def _ctrl_c_in_a_callback() -> None:
    """Send this process a Ctrl-C from inside a ctypes callback, as C calls it."""

    def callback():
        signal.raise_signal(signal.SIGINT)  # the handler runs here, in the callback

    _CALLBACK(callback)()


@pytest.fixture
def ctrl_c_raises():
    """Python's own SIGINT handler, whatever the test runner set (restored afterwards)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_a_callback_swallows_a_ctrl_c(ctrl_c_raises):
    """The premise: without the block the Ctrl-C is gone, and ctypes reports it as unraisable."""
    hook = sys.unraisablehook
    seen = []
    sys.unraisablehook = seen.append
    try:
        _ctrl_c_in_a_callback()  # returns: nothing raised
    finally:
        sys.unraisablehook = hook
    assert [type(u.exc_value) for u in seen] == [KeyboardInterrupt]


def test_held_raises_a_ctrl_c_sent_in_a_callback_as_the_block_ends_and_prints_nothing(
        ctrl_c_raises, capsys):
    """Under held the handler raises nothing, so nothing is there for ctypes to drop."""
    after = []
    hook = sys.unraisablehook
    seen = []
    sys.unraisablehook = seen.append
    try:
        with pytest.raises(KeyboardInterrupt), _ctrl_c.held():
            _ctrl_c_in_a_callback()
            after.append("the block went on")  # as the compile does
    finally:
        sys.unraisablehook = hook
    assert after == ["the block went on"]
    assert seen == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert "KeyboardInterrupt" not in capsys.readouterr().err


def test_held_leaves_an_ignored_ctrl_c_ignored():
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with _ctrl_c.held():
            signal.raise_signal(signal.SIGINT)
            _ctrl_c_in_a_callback()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)


def test_held_hands_a_ctrl_c_to_the_handler_once_the_block_is_done(ctrl_c_raises):
    after = []
    with pytest.raises(KeyboardInterrupt), _ctrl_c.held():
        signal.raise_signal(signal.SIGINT)
        after.append("the block went on")
    assert after == ["the block went on"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# --------------------------------------------------------------------------- where it counts
@pytest.fixture
def compiling_kernel(monkeypatch):
    """The kernels' entry point, with a Ctrl-C swallowed during its first call (as while numba
    compiles it)."""
    from frozenlab.algorithms import kernels

    real = kernels.run
    calls = []

    def run(*args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            _ctrl_c_in_a_callback()
        return real(*args, **kwargs)

    monkeypatch.setattr(kernels, "run", run)
    return calls


def test_train_raises_a_ctrl_c_swallowed_in_its_kernel(ctrl_c_raises, compiling_kernel):
    with pytest.raises(KeyboardInterrupt):
        train("q_learning", "4x4", episodes=200, seed=0)
    assert len(compiling_kernel) == 1  # the first call, not the end of the run


def test_frozenlab_train_says_interrupted_with_status_130(ctrl_c_raises, compiling_kernel,
                                                          capsys):
    assert main(["train", "-a", "sarsa", "-m", "4x4", "-n", "200", "--quiet"]) == 130
    assert one_line_error(capsys.readouterr().err) == "frozenlab: error: interrupted"


def test_a_study_stops_at_a_ctrl_c_swallowed_in_its_first_kernel(ctrl_c_raises,
                                                                 compiling_kernel, tmp_path):
    study = read_study(write_study(tmp_path, 'name = "s"\nseeds = 3\nalgorithms = ["mc"]\n'
                                             '[[lakes]]\nmap = "4x4"\nepisodes = 100\n'))
    with pytest.raises(StudyInterrupted, match="interrupted: 0 of 3 runs finished and kept"):
        run_study(study, tmp_path / "out", workers=1, progress=False)
    assert len(compiling_kernel) == 1


def test_the_reports_chain_powers_raise_a_swallowed_ctrl_c(ctrl_c_raises, monkeypatch):
    from frozenlab.report import _chain_power, long_episodes

    real = _chain_power.squarings

    def squarings(*args):
        _ctrl_c_in_a_callback()
        return real(*args)

    monkeypatch.setattr(_chain_power, "squarings", squarings)
    model = TabularModel.from_lake(["SFG", "FFF"])
    with pytest.raises(KeyboardInterrupt):
        long_episodes.long_episode_shares(model, np.zeros((6, 4)), 0.0, cap=7, bound=100)


# --------------------------------------------------------------------------- waits
def test_wait_raises_a_ctrl_c_only_once_concurrent_futures_has_returned(ctrl_c_raises,
                                                                        monkeypatch):
    """A KeyboardInterrupt raised inside concurrent.futures can leave one of its locks held
    (seen: the runner hung on a second Ctrl-C, its pool's manager thread waiting for a future's
    lock for ever). _ctrl_c.wait holds a Ctrl-C that arrives inside the library's wait and
    raises it once that wait has returned."""
    from concurrent import futures

    real = futures.wait
    returned = []

    def wait(*args, **kwargs):
        signal.raise_signal(signal.SIGINT)  # as if it arrived while the library held a lock
        out = real(*args, **kwargs)
        returned.append(True)
        return out

    monkeypatch.setattr(_ctrl_c.futures, "wait", wait)
    future: futures.Future = futures.Future()
    with pytest.raises(KeyboardInterrupt):
        _ctrl_c.wait([future])
    assert returned == [True]


def test_wait_and_result_of_wait_in_steps_and_give_what_the_futures_give(ctrl_c_raises):
    import threading
    from concurrent import futures

    first, second = futures.Future(), futures.Future()
    timer = threading.Timer(3 * _ctrl_c.POLL, first.set_result, args=["done"])
    timer.start()
    done, not_done = _ctrl_c.wait([first, second])  # longer than a step: it goes on waiting
    assert (done, not_done) == ({first}, {second})
    assert _ctrl_c.wait([second], timeout=0) == (set(), {second})
    assert _ctrl_c.result_of(first) == "done"
    second.set_exception(ZeroDivisionError())
    with pytest.raises(ZeroDivisionError):
        _ctrl_c.result_of(second)
    with pytest.raises(ValueError, match="return_when: expected FIRST_COMPLETED or "
                                         "ALL_COMPLETED, got 'FIRST_EXCEPTION'"):
        _ctrl_c.wait([first], return_when=futures.FIRST_EXCEPTION)
