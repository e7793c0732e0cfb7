"""``train()`` runs its kernel in parts (``training.CHUNKING``), each going on where the last
stopped: the results are those of one call, bit for bit, whatever the parts: one episode each,
a number of episodes that does not divide the run, a few units of work, parts sized by the
clock. A progress callback sees every part; a Ctrl-C between parts propagates as a
KeyboardInterrupt and leaves nothing behind."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from frozenlab import training
from frozenlab.algorithms import ALGORITHMS
from frozenlab.model import TabularModel
from frozenlab.planning import GroundTruth
from frozenlab.training import Chunking, train
from helpers import assert_same_bits

#: One call for the whole run: the reference.
ONE_CALL = Chunking(first_work=1 << 62)
#: Parts of every kind: by episodes (1, and 7, which divides none of the runs below), by work
#: (1 unit: one episode per call; 37 units: a few episodes, stopping inside a run of them), and
#: by the clock (a part sized to 10 µs, which the timing changes from one part to the next).
CHUNKINGS = {
    "one episode": Chunking(first_work=1 << 62, episodes=1),
    "7 episodes": Chunking(first_work=1 << 62, episodes=7),
    "1 unit of work": Chunking(first_work=1, min_work=1, max_work=1),
    "37 units of work": Chunking(first_work=37, min_work=37, max_work=37),
    "by the clock": Chunking(seconds=1e-5, first_work=50, min_work=1),
}
TIMING = ("elapsed_seconds", "steps_per_second")
EPISODES = 150  # 150 % 7 == 3


def _train(monkeypatch, chunking: Chunking, *args, **kwargs):
    calls = []
    monkeypatch.setattr(training, "CHUNKING", chunking)
    result = train(*args, progress=lambda done, total: calls.append((done, total)), **kwargs)
    return result, calls


def _assert_same_run(a, b):
    assert_same_bits(a, b)
    assert a.greedy_checks == b.greedy_checks
    assert a.config == b.config
    # one ground truth for both when they share a model (the summaries' solves, once)
    truth = GroundTruth(a.model) if a.model is b.model else None
    assert {k: v for k, v in a.summary(truth).items() if k not in TIMING} == \
        {k: v for k, v in b.summary(truth).items() if k not in TIMING}


@pytest.mark.parametrize("chunking", sorted(CHUNKINGS))
@pytest.mark.parametrize("slip,check_every", [(0.0, None), (0.2, None), (0.2, 1), (0.2, 10)],
                         ids=["deterministic", "slippery", "slippery-every", "slippery-10"])
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_parts_give_the_bits_of_one_call(monkeypatch, algorithm, slip, check_every, chunking):
    kw = dict(episodes=EPISODES, seed=4, slip=slip, check_every=check_every,
              # a visit-count α for Monte Carlo: its counts and the trace's mean α carry over
              alpha="visit_count" if algorithm == "mc" else None)
    model = TabularModel.from_lake("4x4", slip=slip)
    kw.pop("slip")
    whole, whole_calls = _train(monkeypatch, ONE_CALL, algorithm, model, **kw)
    parts, calls = _train(monkeypatch, CHUNKINGS[chunking], algorithm, model, **kw)
    _assert_same_run(parts, whole)
    assert whole_calls == [(0, EPISODES), (EPISODES, EPISODES)]
    done = [d for d, _ in calls]
    assert done[0] == 0 and done[-1] == EPISODES and all(t == EPISODES for _, t in calls)
    assert all(a < b for a, b in zip(done, done[1:], strict=False))  # every part moved on
    if chunking in ("one episode", "1 unit of work"):
        assert done == list(range(EPISODES + 1))
    elif chunking == "7 episodes":
        assert done == [*range(0, EPISODES, 7), EPISODES]
    else:
        assert len(done) > 3  # the check can fail: these did cut the run


def test_parts_on_a_larger_lake_with_double_q_tables_and_a_cap(monkeypatch):
    """10x10 under the report's protocol (no step limit, a cap): long episodes, a part ends
    after the episode that used up its work, Double Q's two tables carried over."""
    kw = dict(episodes=400, seed=2, max_steps=None, step_cap=500)
    whole, _ = _train(monkeypatch, ONE_CALL, "double_q", "10x10", **kw)
    parts, calls = _train(monkeypatch, Chunking(first_work=999, min_work=999, max_work=999),
                          "double_q", "10x10", **kw)
    _assert_same_run(parts, whole)
    assert len(calls) > 10


def test_the_default_parts_follow_the_clock(monkeypatch):
    """With the default chunking a run whose work fits in the first part is one call, and a
    longer one is cut into parts of about ``seconds`` each."""
    _, calls = _train(monkeypatch, training.CHUNKING, "q_learning", "4x4", episodes=300)
    assert calls == [(0, 300), (300, 300)]
    fast = dataclasses.replace(training.CHUNKING, seconds=1e-4, first_work=1 << 10)
    whole, _ = _train(monkeypatch, ONE_CALL, "sarsa", "10x10", episodes=3000, seed=1)
    parts, calls = _train(monkeypatch, fast, "sarsa", "10x10", episodes=3000, seed=1)
    _assert_same_run(parts, whole)
    assert len(calls) > 5


def test_a_ctrl_c_between_parts_propagates_and_leaves_train_usable(monkeypatch):
    """A KeyboardInterrupt raised between two parts (where Python sees a Ctrl-C) comes out of
    train() as it is; the next call is unaffected."""
    monkeypatch.setattr(training, "CHUNKING", Chunking(first_work=1 << 62, episodes=10))
    seen = []

    def interrupt(done, total):
        seen.append(done)
        if done >= 30:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train("q_learning", "4x4", episodes=EPISODES, seed=1, progress=interrupt)
    assert seen == [0, 10, 20, 30]
    again, _ = _train(monkeypatch, ONE_CALL, "q_learning", "4x4", episodes=EPISODES, seed=1)
    direct, _ = _train(monkeypatch, ONE_CALL, "q_learning", "4x4", episodes=EPISODES, seed=1)
    _assert_same_run(again, direct)


def test_progress_must_be_a_function():
    with pytest.raises(TypeError, match=r"^progress: expected a function of \(episodes done, "
                                        r"episodes\), got 3$"):
        train("q_learning", "4x4", episodes=5, progress=3)


def test_elapsed_is_the_kernels_time_over_all_parts(monkeypatch):
    result, calls = _train(monkeypatch, CHUNKINGS["7 episodes"], "sarsa", "4x4",
                           episodes=EPISODES)
    assert len(calls) == 23 and 0 < result.elapsed < 10
    assert np.isfinite(result.summary()["steps_per_second"])
