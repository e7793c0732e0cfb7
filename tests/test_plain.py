"""frozenlab.plain, the boxes in plain Python, beyond tests/test_learners.py's bit-for-bit cases:
replaying a run of train(), a drawn start state (Taxi), the sample average, every-visit MC,
no numba, and one-line errors."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from frozenlab import TabularModel, plain, train
from frozenlab.algorithms import ALGORITHMS


def _same(run: plain.Run, res) -> None:
    np.testing.assert_array_equal(run.outcomes, res.outcomes)
    np.testing.assert_array_equal(run.lengths, res.lengths)
    np.testing.assert_array_equal(run.returns, res.returns)
    np.testing.assert_array_equal(run.q, res.q)


def test_replay_gives_train_with_its_defaults():
    # train()'s own defaults (ε decaying, q_init 1), read back from the run by replay()
    fast = train("q_learning", "4x4", episodes=300, seed=7)
    slow = plain.replay(fast)
    _same(slow, fast)
    np.testing.assert_array_equal(slow.greedy_lengths, fast.greedy_lengths)
    assert fast.config["q_init"] != 0.0  # the terminal rows stay 0, the others start at q_init
    assert np.all(slow.q[fast.model.terminal] == 0.0)
    by_hand = plain.q_learning("4x4", episodes=300, seed=7, gamma=0.99, epsilon=fast.epsilons,
                               alpha=fast.alphas, max_steps=100, q_init=1.0)
    np.testing.assert_array_equal(by_hand.q, fast.q)


@pytest.mark.parametrize("algorithm, kwargs", [
    ("mc", {"alpha": "visit_count", "first_visit": False}),
    ("double_q", {"alpha": "visit_count", "slip": 0.2}),
    ("sarsa", {"max_steps": None, "step_cap": 30}),
    ("expected_sarsa", {"rewards": "reshaped", "actions": "valid"}),
])
def test_replay_reads_every_argument(algorithm, kwargs):
    fast = train(algorithm, "4x4", episodes=150, seed=4, **kwargs)
    _same(plain.replay(fast), fast)


@pytest.mark.parametrize("kwargs, needle", [
    ({"alpha": "visit_count:0.8"}, "alpha: the plain learners take 1/n, not 1/n^0.8"),
    ({"learn_truncated": False}, "learn_truncated: the plain Monte Carlo learns from every"),
])
def test_replay_refuses_what_the_boxes_do_not_do(kwargs, needle):
    with pytest.raises(ValueError, match=needle.replace("^", r"\^")):
        plain.replay(train("mc", "4x4", episodes=5, **kwargs))


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_a_drawn_start_state(algorithm):
    # Taxi starts from a distribution over 300 states: both draw it from the same stream.
    model = TabularModel.from_gymnasium(gym.make("Taxi-v4"))
    assert np.count_nonzero(model.start) > 1
    kw = dict(episodes=20, seed=3, gamma=0.9, epsilon=0.5, alpha=0.5, max_steps=40, q_init=0.0)
    run = plain.learn(algorithm, model, **kw)
    _same(run, train(algorithm, model, **kw))
    assert run.greedy_lengths is None


@pytest.mark.parametrize("algorithm", ["mc", "double_q", "sarsa"])
def test_the_sample_average(algorithm):
    kw = dict(episodes=200, seed=1, gamma=0.9, epsilon=0.2, alpha="visit_count", max_steps=60,
              q_init=0.0)
    run = plain.learn(algorithm, "4x4", **kw)
    _same(run, train(algorithm, "4x4", **kw))


def test_every_visit_monte_carlo():
    kw = dict(episodes=200, seed=2, gamma=0.9, epsilon=0.3, alpha=0.2, max_steps=50, q_init=0.0)
    every = plain.monte_carlo("4x4", first_visit=False, **kw)
    _same(every, train("mc", "4x4", first_visit=False, **kw))
    assert not np.array_equal(every.q, plain.monte_carlo("4x4", **kw).q)


def test_plain_needs_no_numba():
    code = ("import sys\nfrom frozenlab import plain\n"
            "run = plain.sarsa('4x4', episodes=20, seed=0)\n"
            "assert run.q.shape == (16, 4)\n"
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    assert out.strip() == "False"


@pytest.mark.parametrize("kwargs, needle", [
    ({"episodes": 0}, "episodes: expected an integer >= 1, got 0"),
    ({"episodes": 3, "epsilon": [0.1, 0.2]},
     "epsilon: expected a number or 3 numbers (one per episode), got 2 numbers"),
    ({"episodes": 2, "epsilon": 1.5}, "epsilon: expected a number in [0, 1], got 1.5"),
    ({"episodes": 2, "alpha": 0.0}, "alpha: expected a number in (0, 1]"),
    ({"episodes": 2, "alpha": "often"}, "alpha: cannot read schedule 'often'; expected e.g. '0.1'"),
    ({"episodes": 2, "seed": -1}, "seed: expected an integer >= 0, got -1"),
    ({"episodes": 2, "max_steps": 0}, "max_steps: expected an integer >= 1, got 0"),
    ({"episodes": 2, "gamma": 2}, "gamma: expected a number in [0, 1], got 2"),
])
def test_bad_arguments_give_one_clear_line(kwargs, needle):
    with pytest.raises(ValueError) as info:
        plain.q_learning("4x4", **kwargs)
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_an_unknown_algorithm():
    with pytest.raises(ValueError, match="algorithm: unknown 'td9'"):
        plain.learn("td9", "4x4", episodes=1)
