"""Ground truth: value iteration and exact policy evaluation, checked by hand and by simulation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from frozenlab import LakeMap, TabularModel, evaluate_policy, value_iteration
from frozenlab.planning import optimal_success_probability


def test_value_iteration_4x4_by_hand():
    # With +1 at the goal, 0 a step and γ = 0.9, the start is 6 moves away: V*(start) = 0.9^5.
    sol = value_iteration(TabularModel.from_lake("4x4"), 0.9)
    assert sol.v[0] == pytest.approx(0.9**5)
    assert sol.v[14] == pytest.approx(1.0)  # next to the goal
    assert sol.q[14, 2] == pytest.approx(1.0) and sol.q[14, 1] == pytest.approx(0.9 * 1.0)
    assert set(np.flatnonzero(sol.optimal_actions[0])) == {1, 2}  # down or right, both 6 moves


def test_optimal_policy_evaluates_to_the_optimum():
    for slip in (0.0, 2 / 3):
        model = TabularModel.from_lake("4x4", slip=slip)
        sol = value_iteration(model, 0.95)
        ev = evaluate_policy(model, sol.policy, 0.95)
        np.testing.assert_allclose(ev.value[~model.terminal], sol.v[~model.terminal], atol=1e-9)


def test_deterministic_policy_success_and_steps():
    model = TabularModel.from_lake("4x4")
    policy = value_iteration(model, 0.9).policy
    ev = evaluate_policy(model, policy, 0.9)
    assert ev.success_start == 1.0 and ev.expected_steps_start == pytest.approx(6)
    stuck = np.zeros(16, dtype=int)  # always left: the robot never leaves the start column
    ev = evaluate_policy(model, stuck, 0.9)
    assert ev.success_start == 0.0 and ev.expected_steps_start == float("inf")


def test_slippery_success_probability_matches_simulation():
    # Exact solve against Gymnasium's own slippery FrozenLake, simulated.
    model = TabularModel.from_lake("4x4", slip=2 / 3)
    policy = value_iteration(model, 0.99).policy
    ev = evaluate_policy(model, policy, 0.99)
    env = gym.make("FrozenLake-v1", is_slippery=True, max_episode_steps=10_000)
    rng_seed, wins, n, steps = 0, 0, 4000, []
    for i in range(n):
        s, _ = env.reset(seed=rng_seed + i)
        for t in range(10_000):  # noqa: B007 (t is read after the loop)
            s, r, term, trunc, _ = env.step(int(policy[s]))
            if term or trunc:
                break
        if r > 0:
            wins += 1
            steps.append(t + 1)
    p = wins / n
    assert abs(p - ev.success_start) < 4 * np.sqrt(p * (1 - p) / n) + 1e-3
    assert abs(np.mean(steps) - ev.expected_steps_start) < 0.05 * ev.expected_steps_start
    best, _ = optimal_success_probability(model)
    assert ev.success_start <= best + 1e-9


def test_planning_scales_to_200x200():
    lake = LakeMap.random(200, 0.25, seed=3)
    model = TabularModel.from_lake(lake)
    sol = value_iteration(model, 0.99)
    ev = evaluate_policy(model, sol.policy, 0.99)
    assert ev.success_start == 1.0
    assert ev.expected_steps_start == pytest.approx(lake.shortest_path_length())


def test_bad_arguments():
    model = TabularModel.from_lake("4x4")
    with pytest.raises(ValueError, match="gamma"):
        value_iteration(model, 1.5)
    with pytest.raises(ValueError, match="policy: expected 16 integer actions"):
        evaluate_policy(model, np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="actions must be in 0..3"):
        evaluate_policy(model, np.full(16, 7))


@pytest.mark.parametrize("gamma", [0.0, 0.9, 0.99, 1.0])
@pytest.mark.parametrize("actions", ["all", "valid"])
def test_deterministic_evaluation_equals_the_linear_solves(gamma, actions):
    """The walk used on deterministic models gives the sparse solver's numbers (to rounding)
    for every state, on random lakes and random policies, loops and holes included."""
    from frozenlab.maps import LakeMap
    from frozenlab.planning import evaluate_policy

    rng = np.random.default_rng(3)
    checked = {"success": 0, "loop": 0}
    for seed in range(12):
        model = TabularModel.from_lake(LakeMap.random(int(rng.integers(3, 9)), 0.25, seed=seed),
                                       rewards="reshaped" if seed % 2 else "original",
                                       actions=actions)
        for _ in range(8):
            policy = np.array([rng.choice(np.flatnonzero(model.valid[s]))
                               for s in range(model.n_states)])
            fast = evaluate_policy(model, policy, gamma, method="walk")
            slow = evaluate_policy(model, policy, gamma, method="linear")
            np.testing.assert_allclose(fast.success, slow.success, rtol=0, atol=1e-12)
            np.testing.assert_allclose(fast.expected_steps, slow.expected_steps, rtol=1e-12)
            np.testing.assert_allclose(fast.value, slow.value, rtol=1e-10, atol=1e-12)
            assert np.array_equal(np.isnan(fast.value), np.isnan(slow.value))
            checked["success"] += bool((fast.success > 0).any())
            checked["loop"] += bool(np.isinf(fast.expected_steps[~model.terminal]).any())
    assert checked["success"] > 0 and checked["loop"] > 0  # both kinds of chain were met


def test_evaluation_methods_are_checked():
    from frozenlab.planning import evaluate_policy

    policy = np.zeros(16, dtype=int)
    with pytest.raises(ValueError, match="method: expected one of auto, walk, linear"):
        evaluate_policy("4x4", policy, method="fast")
    with pytest.raises(ValueError, match="method: 'walk' needs a deterministic model"):
        evaluate_policy(TabularModel.from_lake("4x4", slip=0.2), policy, method="walk")


def test_ground_truth_keeps_each_answer_and_gives_the_plain_functions_bits():
    from frozenlab.planning import (
        GroundTruth,
        evaluate_policy,
        optimal_success_probability,
        shortest_path_moves,
        value_iteration,
    )

    model = TabularModel.from_lake("4x4", slip=0.2)
    truth = GroundTruth(model, evaluation_floats=0)  # keeps the 16 most recent evaluations
    solution = truth.value_iteration(0.9)
    assert truth.value_iteration(0.9) is solution and not solution.q.flags.writeable
    np.testing.assert_array_equal(solution.q, value_iteration(model, 0.9).q)
    assert truth.optimal_success == optimal_success_probability(model)[0]
    assert truth.shortest_path_moves is None is shortest_path_moves(model)
    assert GroundTruth(TabularModel.from_lake("4x4")).shortest_path_moves == 6
    policy = np.zeros(16, dtype=np.int64)
    first = truth.evaluate(policy, 0.9)
    assert truth.evaluate(policy.copy(), 0.9) is first
    np.testing.assert_array_equal(first.value, evaluate_policy(model, policy, 0.9).value)
    for k in range(1, 21):  # more distinct policies than are kept: the oldest is evaluated anew
        truth.evaluate(np.array([int(d) for d in np.base_repr(k, 4).zfill(16)]), 0.9)
    again = truth.evaluate(policy, 0.9)
    assert again is not first and np.array_equal(again.value, first.value)
