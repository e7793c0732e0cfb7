"""The three readings of the report's "episode number", the late share of reaching, the paired
bootstrap and Holm's correction, each against values worked out by hand or by numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frozenlab import metrics
from frozenlab.model import CONTINUE, FAIL, GOAL

G, F, C = GOAL, FAIL, CONTINUE


def test_first_episode_and_until_always_differ_on_a_flipping_policy():
    # correct after episodes 3, 4, then wrong after 5, then right after 6..8
    ok = np.array([False, False, True, True, False, True, True, True])
    assert metrics.first_episode(ok) == 3
    assert metrics.episodes_until_always(ok) == 6
    assert metrics.first_episode(np.zeros(4, bool)) is None
    assert metrics.first_episode(np.ones(4, bool)) == 1


def test_episodes_to_stable_by_hand():
    # window 2, level 0.5: a window needs 1 goal of 2.
    # episodes:   1  2  3  4  5  6  7
    outcomes = [F, F, G, F, F, G, G]
    # windows ending at 2..7: (F,F)=0 (F,G)=1 (G,F)=1 (F,F)=0 (F,G)=1 (G,G)=2
    # the last short window ends at episode 5, so stable from episode 6
    assert metrics.episodes_to_stable(outcomes, window=2, level=0.5) == 6
    # level 1: only the window ending at 7 is full, so stable from 7
    assert metrics.episodes_to_stable(outcomes, window=2, level=1.0) == 7
    # level 0: every window passes, stable from the first full window
    assert metrics.episodes_to_stable(outcomes, window=2, level=0.0) == 2
    # the last window short: never
    assert metrics.episodes_to_stable([G, G, F, F], window=2, level=0.5) is None
    # fewer episodes than the window: never
    assert metrics.episodes_to_stable([G], window=2, level=0.5) is None
    # a cut episode is not a goal
    assert metrics.episodes_to_stable([G, C, G, G], window=2, level=1.0) == 4


def test_episodes_to_stable_level_is_a_share_of_the_window():
    # window 10, level 0.8: 8 of 10 goals; 0.8 * 10 is 8.000000000000002 in floats, and 8
    # goals must pass
    outcomes = [F, F] + [G] * 8
    assert metrics.episodes_to_stable(outcomes, window=10, level=0.8) == 10
    assert metrics.episodes_to_stable([F] * 3 + [G] * 7, window=10, level=0.8) is None


def test_episodes_to_stable_against_a_loop():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(1, 40))
        outcomes = rng.choice([G, F, C], size=n, p=[0.7, 0.2, 0.1])
        w = int(rng.integers(1, 8))
        q = float(rng.choice([0.0, 0.3, 0.5, 0.7, 1.0]))
        want = None
        for e in range(w, n + 1):
            if all(np.mean(outcomes[i - w:i] == G) >= q - 1e-12 for i in range(e, n + 1)):
                want = e
                break
        assert metrics.episodes_to_stable(outcomes, window=w, level=q) == want


@pytest.mark.parametrize("window, level, what", [(0, 0.5, "window"), (2.5, 0.5, "window"),
                                                 (True, 0.5, "window"), (2, 1.5, "level"),
                                                 (2, -0.1, "level")])
def test_episodes_to_stable_refuses_bad_parameters(window, level, what):
    with pytest.raises(ValueError, match=f"^{what}: expected"):
        metrics.episodes_to_stable([G, G], window=window, level=level)


def test_share_reaching_late_by_hand():
    outcomes = [F] * 18 + [G, F]      # last 10% of 20 episodes: the last 2
    assert metrics.share_reaching_late(outcomes) == 0.5
    assert metrics.share_reaching_late([G, F, F]) == 0.0   # at least one episode: the last
    assert metrics.share_reaching_late([]) is None


def test_summary_holds_the_readings():
    import frozenlab

    result = frozenlab.train("q_learning", "4x4", episodes=400, seed=2)
    s = result.summary()
    ok = metrics.greedy_correct(result.greedy_lengths)
    assert s["first_correct"] == metrics.first_episode(ok)
    assert s["episodes_to_stable"] == metrics.episodes_to_stable(result.outcomes, 100, 0.8)
    assert (s["stable_window"], s["stable_level"]) == (100, 0.8)
    assert s["first_correct"] <= s["episodes_to_correct"]
    assert s["ratio_reaching_late"] == pytest.approx(np.mean(result.outcomes[-40:] == G))


def test_paired_difference_against_numpy():
    rng = np.random.default_rng(0)
    a = rng.normal(1.0, 1.0, 12)
    b = a - 0.3 + rng.normal(0, 0.1, 12)
    b[4] = math.nan                       # that pair is dropped
    got = metrics.paired_difference(a, b, n_boot=5000, seed=7)
    d = np.delete(a - b, 4)
    idx = np.random.default_rng(7).integers(0, d.size, size=(5000, d.size))
    boot = d[idx].mean(axis=1)
    assert got["n"] == 11
    assert got["mean"] == pytest.approx(d.mean())
    assert (got["low"], got["high"]) == pytest.approx(tuple(np.quantile(boot, [0.025, 0.975])))
    assert got["p"] == pytest.approx(min(1, 2 * min(np.mean(boot <= 0), np.mean(boot >= 0))))
    assert got["low"] > 0 and got["p"] < 0.05


def test_paired_difference_sees_what_unpaired_intervals_miss():
    # seeds differ a lot from each other, the method by a little on every seed
    base = np.arange(20.0)
    a, b = base + 0.5, base
    paired = metrics.paired_difference(a, b)
    assert paired["p"] == 0.0 and paired["low"] == paired["high"] == 0.5
    _, low, high = metrics.bootstrap_diff_ci(a, b)
    assert low < 0 < high


def test_paired_difference_edge_cases():
    assert metrics.paired_difference([1, 2], [1, 2])["p"] == 1.0
    empty = metrics.paired_difference([math.nan], [1.0])
    assert empty["n"] == 0 and math.isnan(empty["mean"])
    with pytest.raises(ValueError, match="^a, b: expected paired samples"):
        metrics.paired_difference([1, 2], [1])


def test_holm_by_hand():
    # sorted 0.01, 0.02, 0.04, 0.3 (m = 4): 0.04, 0.06, 0.08, 0.3
    adjusted, rejected = metrics.holm([0.3, 0.01, 0.04, 0.02])
    assert adjusted == pytest.approx([0.3, 0.04, 0.08, 0.06])
    assert rejected == [False, True, False, False]
    # monotone: a later step never undercuts an earlier one; NaN left out of m
    adjusted, rejected = metrics.holm([0.01, math.nan, 0.011])
    assert adjusted[0] == pytest.approx(0.02) and adjusted[2] == pytest.approx(0.02)
    assert math.isnan(adjusted[1]) and rejected == [True, False, True]


def test_runs_score_by_hand():
    values = [10.0, 20.0, 30.0, 40.0]
    assert metrics.runs_score(25.0, values) == 0.0          # 2 below of 4: the median
    assert metrics.runs_score(20.0, values) == 0.25         # (1 + 0.5) / 4 = 0.375 -> 0.25
    assert metrics.runs_score(5.0, values) == 1.0           # beyond all
    assert metrics.runs_score(50.0, values) == 1.0
    # never ranks above every number: a NaN seed is above 45, and None scores the share found
    assert metrics.runs_score(45.0, [10.0, 20.0, 30.0, math.nan]) == 0.5   # p = 3/4
    assert metrics.runs_score(None, [10.0, math.nan, math.nan, math.nan]) == 0.25
    assert metrics.runs_score(None, [math.nan] * 3) == 0.0
    assert metrics.runs_score(None, [1.0, 2.0]) == 1.0
    assert math.isnan(metrics.runs_score(1.0, []))


def test_within_runs_by_hand():
    values = np.arange(1.0, 21.0)                   # 2.5th and 97.5th percentiles 1.475, 19.525
    assert metrics.within_runs(1.5, values) and metrics.within_runs(19.5, values)
    assert not metrics.within_runs(1.4, values) and not metrics.within_runs(19.6, values)
    assert metrics.within_runs(None, [1.0, math.nan]) and not metrics.within_runs(None, [1.0])
    assert not metrics.within_runs(3.0, [math.nan, math.nan])
