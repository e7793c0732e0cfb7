"""The greedy check on stochastic models (the trace's ``greedy_success``): after each episode
the exact success probability of the greedy policy, as ``planning.evaluate_policy`` (a sparse
linear solve) computes it independently; computed only when the policy changed since the last
check (carried forward otherwise, which loses nothing), at the episodes ``check_every`` asks
for, and by default within its budget; it never changes what is learned."""

from __future__ import annotations

import numpy as np
import pytest

from frozenlab import train
from frozenlab.algorithms import ALGORITHMS
from frozenlab.algorithms.arguments import (
    CHECK_FIXED_UNITS,
    OPS_PER_UNIT,
    band_width,
    solve_units,
)
from frozenlab.algorithms.books import CHECK_COST_RATIO
from frozenlab.maps import LakeMap
from frozenlab.model import CONTINUE, GOAL, TabularModel
from frozenlab.planning import evaluate_policy

#: The random 8x8 lake of issue 19's example (slip 0.2): some greedy policies on it keep the
#: robot against a wall with a small chance of sliding off, whose chains need millions of
#: sweeps of an iteration.
LAKE8 = LakeMap.random(8, seed=0)
SLIPPERY = {"4x4 slip 2/3": ("4x4", 2 / 3), "8x8 slip 0.2": (LAKE8, 0.2)}
#: Constant schedules: the first k episodes of a run are then a run of k episodes.
CONSTANT = dict(epsilon=0.3, alpha=0.1, gamma=0.95)


def _model(name: str) -> TabularModel:
    lake, slip = SLIPPERY[name]
    return TabularModel.from_lake(lake, slip=slip)


def _exact(model: TabularModel, q: np.ndarray) -> float:
    return evaluate_policy(model, model.greedy_policy(q), 0.99).success_start


@pytest.mark.parametrize("lake", sorted(SLIPPERY))
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_check_is_the_exact_value_of_the_greedy_policy(algorithm, lake):
    """With ``check_every=1`` the value after episode k is the exact success probability of
    the greedy policy of the Q table after k episodes (a run of k episodes: the same first k
    episodes, its last value checked)."""
    model = _model(lake)
    n = 160
    full = train(algorithm, model, episodes=n, seed=5, check_every=1, **CONSTANT)
    for k in (1, 2, 3, 10, 41, 77, 100, 133, 159, 160):
        part = train(algorithm, model, episodes=k, seed=5, check_every=1, **CONSTANT)
        assert part.outcomes.tobytes() == full.outcomes[:k].tobytes()  # the same learning
        exact = _exact(model, part.q)
        assert abs(float(part.greedy_success[-1]) - exact) <= 1e-6, (k, exact)
        assert full.greedy_success[k - 1] == part.greedy_success[-1], k
    assert full.summary()["success_probability"] == pytest.approx(
        float(full.greedy_success[-1]), abs=1e-6)


def _iterated(model: TabularModel, policy: np.ndarray, tol=1e-10, sweeps=100_000) -> float:
    """The check before issue 19: x ← P x + b from x = 0 until a sweep moves less than
    ``tol``, at most ``sweeps`` sweeps."""
    S = model.n_states
    P, b = np.zeros((S, S)), np.zeros(S)
    for s in range(S):
        a = policy[s]
        for k in range(model.max_outcomes):
            p = model.prob[s, a, k]
            if model.outcome[s, a, k] == GOAL:
                b[s] += p
            elif model.outcome[s, a, k] == CONTINUE and p > 0:
                P[s, model.next_state[s, a, k]] += p
    x = np.zeros(S)
    for _ in range(sweeps):
        y = P @ x + b
        done = np.abs(y - x).max() < tol
        x = y
        if done:
            break
    return float(model.start @ x)


def test_the_example_of_issue_19_is_exact_where_the_iteration_was_not():
    """Expected SARSA on the random 8x8 lake, slip 0.2, 4000 episodes (the defaults): its final
    greedy policy's chain leaks out of a corner so slowly that 10⁵ sweeps of the iteration
    reach half of the value. The check gives the exact value (the summary's, a sparse
    solve)."""
    model = TabularModel.from_lake(LAKE8, slip=0.2)
    result = train("expected_sarsa", model, episodes=4000, seed=0)
    exact = result.summary()["success_probability"]
    assert abs(float(result.greedy_success[-1]) - exact) <= 1e-6
    iterated = _iterated(model, result.greedy_policy())
    assert exact - iterated > 0.3  # the check above can fail: the old check was this far off


def test_the_check_runs_exactly_when_the_policy_changed():
    """``greedy_checks`` with ``check_every=1``: one check after the first episode and one
    after each later episode whose greedy policy differs from the one before (counted from
    runs of k episodes)."""
    model = _model("4x4 slip 2/3")
    n = 80
    full = train("q_learning", model, episodes=n, seed=2, check_every=1, **CONSTANT)
    policies = [train("q_learning", model, episodes=k, seed=2, **CONSTANT).greedy_policy()
                for k in range(1, n + 1)]
    changes = sum(not np.array_equal(a, b) for a, b in zip(policies, policies[1:],
                                                             strict=False))
    assert 0 < changes < n - 1  # the policy both changed and stayed: the count means something
    assert full.greedy_checks == 1 + changes


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_default_checks_within_its_budget_and_each_check_is_exact(algorithm):
    """The default (``check_every`` None): the same learning as checking every change; every
    value it records is the exact value at the episode it was recorded (each change of its
    trace, the first and the last episode), and its checks cost at most a quarter of the
    learning's work plus one check (and the last)."""
    model = TabularModel.from_lake(LAKE8, slip=0.2)
    kw = dict(episodes=1500, seed=1)
    default = train(algorithm, model, **kw)
    every = train(algorithm, model, check_every=1, **kw)
    tenth = train(algorithm, model, check_every=10, **kw)
    for other in (every, tenth):
        for name in ("q", "outcomes", "lengths", "returns"):
            assert getattr(default, name).tobytes() == getattr(other, name).tobytes()
    assert default.config["check_every"] is None and every.config["check_every"] == 1
    d, e = default.greedy_success, every.greedy_success
    changed = np.flatnonzero(d[1:] != d[:-1]) + 1
    assert d[0] == e[0] and d[-1] == e[-1]
    assert np.array_equal(d[changed], e[changed])
    units = int(default.lengths.sum()) + kw["episodes"]
    per_check = solve_units(model.n_states, band_width(model), model.max_outcomes)
    assert default.greedy_checks <= 2 + units / (CHECK_COST_RATIO * per_check)
    assert default.greedy_checks <= every.greedy_checks
    # with check_every=10: the exact value at episodes 0, 10, 20, ... held until the next
    n = kw["episodes"]
    held = e[(np.arange(n) // 10) * 10]
    held[-1] = e[-1]
    assert np.array_equal(tenth.greedy_success, held)


def test_the_budget_binds_where_the_policy_changes_fast():
    """The check above can fail: on this run the policy changes after most episodes, and the
    default checks far fewer times than after every change."""
    model = TabularModel.from_lake(LAKE8, slip=0.2)
    default = train("expected_sarsa", model, episodes=1500, seed=1)
    every = train("expected_sarsa", model, episodes=1500, seed=1, check_every=1)
    assert every.greedy_checks > 500 and default.greedy_checks < every.greedy_checks / 2


def test_deterministic_lakes_walk_after_every_episode_whatever_check_every():
    a = train("q_learning", "4x4", episodes=300, seed=1)
    b = train("q_learning", "4x4", episodes=300, seed=1, check_every=7)
    assert a.greedy_checks is None and a.greedy_success is None
    assert a.config["check_every"] == 1 and b.config["check_every"] == 7
    assert a.greedy_lengths.tobytes() == b.greedy_lengths.tobytes()


def test_the_band_is_a_lakes_number_of_columns_and_the_units_follow_it():
    assert band_width(TabularModel.from_lake("4x4", slip=0.2)) == 4
    assert band_width(TabularModel.from_lake(LAKE8, slip=0.2)) == 8
    wide = LakeMap.parse(["SFFFFFF", "FFFHFFF", "FFFFFFG"])
    assert band_width(TabularModel.from_lake(wide, slip=0.1)) == 7
    tall = LakeMap.parse(["SF", "FF", "HF", "FG"])
    assert band_width(TabularModel.from_lake(tall, slip=0.1)) == 2
    # a fixed part, and S·(w² + 2w + 1 + 4K) operations at OPS_PER_UNIT a unit, rounded up
    assert solve_units(64, 8, 3) == CHECK_FIXED_UNITS + -(-64 * (64 + 16 + 1 + 12) //
                                                          OPS_PER_UNIT)
    assert solve_units(1, 0, 1) == CHECK_FIXED_UNITS + 1


def test_check_every_is_an_integer_of_at_least_one():
    with pytest.raises(ValueError, match="^check_every: expected an integer >= 1, got 0"):
        train("q_learning", "4x4", episodes=5, slip=0.2, check_every=0)

