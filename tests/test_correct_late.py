"""``correct_late``: the share of the last half of training after which the greedy policy was
correct, by hand on flags and on a real run's per-episode greedy checks."""

from __future__ import annotations

import numpy as np
import pytest

import frozenlab as fl
from frozenlab.metrics import episodes_until_always, share_correct_late


@pytest.mark.parametrize("flags, share, until", [
    ([], None, None),
    ([1], 1.0, 1),
    ([0, 0, 1, 1], 1.0, 3),          # settled before halfway
    ([1, 1, 0, 1], 0.5, 4),          # flips late: "correct from episode 4" hides it
    ([1, 0, 1, 0, 1], 2 / 3, 5),     # n = 5: the last half is episodes 3..5
    ([1, 1, 1, 0], 0.5, None),
])
def test_share_correct_late_by_hand(flags, share, until):
    ok = np.array(flags, dtype=bool)
    assert share_correct_late(ok) == share
    assert episodes_until_always(ok) == until


def test_a_runs_correct_late_is_its_greedy_checks_over_the_last_half():
    # constant ε and α: the greedy policy can still flip late in training
    r = fl.train("sarsa", "4x4", episodes=301, seed=3, epsilon=0.3, alpha=0.5, max_steps=100)
    ok = r.greedy_lengths >= 0
    assert r.summary()["correct_late"] == pytest.approx(ok[150:].mean())
    assert 0.0 <= r.summary()["correct_late"] <= 1.0
