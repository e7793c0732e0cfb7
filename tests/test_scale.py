"""Scale: big and rectangular lakes load, generate, plan and train; a 10^7-episode run keeps a
compact trace. Memory grows with states × actions."""

from __future__ import annotations

import numpy as np
import pytest

from frozenlab import LakeMap, TabularModel, train, value_iteration
from frozenlab.training import TRACE_BYTES_PER_EPISODE


def test_200x200_and_rectangular_lakes_train():
    for shape in ((200, 200), (50, 300)):
        lake = LakeMap.random(shape, 0.25, seed=7)
        model = TabularModel.from_lake(lake)
        # model memory: (S, A, K) arrays, a handful of bytes per state-action
        per_sa = sum(getattr(model, n).nbytes for n in
                     ("next_state", "prob", "reward", "outcome", "n_outcomes", "valid"))
        assert per_sa / (model.n_states * model.n_actions) < 40
        sol = value_iteration(model, 0.99)
        assert sol.v[model.start_state] > 0
        res = train("q_learning", model, episodes=300, seed=0, max_steps=2000)
        assert res.q.shape == (shape[0] * shape[1], 4)
        assert np.isfinite(res.q).all() and res.steps > 0


@pytest.mark.slow
def test_ten_million_episodes_keep_a_compact_trace():
    res = train("q_learning", "4x4", episodes=10_000_000, seed=0, epsilon=0.1, alpha=0.1)
    trace_bytes = sum(a.nbytes for a in (res.outcomes, res.lengths, res.returns,
                                         res.greedy_lengths))
    assert trace_bytes == 10_000_000 * TRACE_BYTES_PER_EPISODE  # 130 MB, 13 bytes an episode
    assert res.summary()["final_path_length"] == 6
