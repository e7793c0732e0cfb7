"""ε and α schedules: values by hand, parsing, validation."""

from __future__ import annotations

import numpy as np
import pytest

from frozenlab import train
from frozenlab.schedules import Schedule


def test_values_by_hand():
    np.testing.assert_allclose(Schedule.linear(1.0, 0.0, 4).values(6), [1, 0.75, 0.5, 0.25, 0, 0])
    np.testing.assert_allclose(Schedule.exponential(1.0, 0.5, 0.2).values(4), [1, 0.5, 0.25, 0.2])
    assert Schedule.constant(0.3).values(3).tolist() == [0.3, 0.3, 0.3]


@pytest.mark.parametrize("text,expected", [
    ("0.1", Schedule.constant(0.1)),
    ("linear:1:0.01:5000", Schedule.linear(1, 0.01, 5000)),
    ("exponential:1:0.999:0.01", Schedule.exponential(1, 0.999, 0.01)),
    ("visit_count", Schedule.visit_count()),
    ({"kind": "linear", "start": 1, "end": 0, "episodes": 10}, Schedule.linear(1, 0, 10)),
])
def test_coerce(text, expected):
    assert Schedule.coerce(text, "epsilon") == expected


@pytest.mark.parametrize("kwargs,needle", [
    ({"alpha": 0.0}, r"alpha: value = 0 is outside \(0, 1\]"),
    ({"alpha": 1.5}, "alpha: value = 1.5 is outside"),
    ({"epsilon": -0.1}, "epsilon: value = -0.1 is outside"),
    ({"epsilon": "linear:1:2:10"}, "epsilon: end = 2 is outside"),
    ({"epsilon": "visit_count"}, "for alpha only"),
    ({"epsilon": "cosine:1"}, "unknown schedule kind 'cosine'"),
    ({"epsilon": {"kind": "linear", "start": 1}}, "needs 'end'"),
    ({"gamma": 1.2}, "gamma: expected a number in"),
    ({"episodes": 0}, "episodes: expected an integer >= 1"),
    ({"seed": -1}, "seed: expected an integer >= 0"),
    ({"max_steps": 0}, "max_steps"),
    ({"q_init": float("nan")}, "q_init"),
])
def test_invalid_hyperparameters_are_refused_before_any_work(kwargs, needle):
    args = {"episodes": 10, "seed": 0, **kwargs}
    with pytest.raises(ValueError, match=needle):
        train("q_learning", "4x4", **args)


def test_unknown_algorithm():
    with pytest.raises(ValueError, match="unknown 'ppo'"):
        train("ppo", "4x4", episodes=1)


@pytest.mark.parametrize("sched", [Schedule.constant(0.2), Schedule.linear(1, 0.1, 9),
                                   Schedule.exponential(1, 0.9, 0.05), Schedule.visit_count(0.8)])
def test_to_dict_round_trips(sched):
    assert Schedule.coerce(sched.to_dict(), "alpha") == sched


def test_result_reports_its_visit_count_schedule():
    res = train("mc", "4x4", episodes=20, seed=0, alpha="visit_count")
    assert res.alpha_schedule == Schedule.visit_count()
    assert res.alphas.shape == (20,) and (res.alphas <= 1).all()


@pytest.mark.parametrize("sched,episodes", [
    (Schedule.constant(0.3), 50),
    (Schedule.linear(1.0, 0.01, 5000), 8000),
    (Schedule.linear(0.5, 0.05, 100_000), 100_000),
    (Schedule.linear(0.9, 0.1, 3), 10),
    (Schedule.exponential(1.0, 0.9998, 0.01), 100_000),
    (Schedule.exponential(0.7, 0.5, 0.0), 1200),  # down through the subnormals to 0
    # past 65536 episodes numba's power turns from repeated squaring to math.pow
    (Schedule.exponential(1.0, 0.99999, 0.0), 200_000),
    (Schedule.exponential(0.9, 0.999993, 1e-3), 70_000),
])
def test_values_are_the_kernels_values_bit_for_bit(sched, episodes):
    """``Schedule.values`` (NumPy) against the formula as the kernels compile it, episode by
    episode: every episode of a short schedule, and of a long one the ends, the turns (linear's
    end, numba's switch of method at k = 65536) and a spread of episodes between."""
    from frozenlab.algorithms.core import schedule_value

    values = sched.values(episodes)
    assert values.shape == (episodes,)
    k = np.arange(episodes)
    if episodes > 3000:
        turns = np.arange(65_530, 65_545)
        k = np.unique(np.concatenate([k[:1000], k[-1000:], k[:: episodes // 2000],
                                      turns[turns < episodes]]))
    kind, a, b, c = sched.encode()
    compiled = np.array([schedule_value(kind, a, b, c, int(j)) for j in k])
    np.testing.assert_array_equal(values[k].view(np.int64), compiled.view(np.int64))


def test_the_bit_for_bit_check_can_fail():
    """The check above compares bits: NumPy's own power (not numba's repeated squaring) differs
    from the kernels' values in some episodes of a long decay."""
    from frozenlab.algorithms.core import schedule_value

    sched = Schedule.exponential(1.0, 0.9998, 0.0)
    kind, a, b, c = sched.encode()
    k = np.arange(0, 60_000, 7)
    naive = a * np.power(b, k.astype(float))
    compiled = np.array([schedule_value(kind, a, b, c, int(j)) for j in k])
    assert np.count_nonzero(naive.view(np.int64) != compiled.view(np.int64)) > 0
