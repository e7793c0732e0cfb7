"""Learners under random valid hyperparameters stay finite; random action sequences keep the
environment's invariants."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import frozenlab  # noqa: F401  (registers the envs)
from frozenlab import train
from frozenlab.algorithms import ALGORITHMS

unit = st.floats(0.0, 1.0)
step = st.floats(0.001, 1.0)
schedules_eps = st.one_of(
    unit,
    st.builds(lambda a, b, n: f"linear:{a}:{b}:{n}", unit, unit, st.integers(1, 500)),
    st.builds(lambda a, d, f: f"exponential:{a}:{d}:{f}", unit, st.floats(0.5, 1.0), unit),
)
schedules_alpha = st.one_of(
    step,
    st.builds(lambda a, b, n: f"linear:{a}:{b}:{n}", step, step, st.integers(1, 500)),
    st.builds(lambda p: f"visit_count:{p}", st.floats(0.51, 1.0)),
)


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(algorithm=st.sampled_from(ALGORITHMS),
       lake=st.sampled_from(["4x4", "10x10"]), rewards=st.sampled_from(
           ["original", "reshaped", (5.0, -5.0, -0.5)]),
       actions=st.sampled_from(["all", "valid"]), slip=st.sampled_from([0.0, 0.2, 2 / 3]),
       gamma=unit, epsilon=schedules_eps, alpha=schedules_alpha,
       q_init=st.floats(-10, 10), seed=st.integers(0, 2**32))
def test_random_valid_hyperparameters_stay_finite(algorithm, lake, rewards, actions, slip, gamma,
                                                  epsilon, alpha, q_init, seed):
    res = train(algorithm, lake, episodes=40, seed=seed, rewards=rewards, actions=actions,
                slip=slip, gamma=gamma, epsilon=epsilon, alpha=alpha, q_init=q_init,
                max_steps=60)
    assert np.all(np.isfinite(res.q))
    assert np.all(np.isfinite(res.returns))
    assert set(np.unique(res.outcomes)) <= {0, 1, 2}
    assert np.all((res.lengths >= 1) & (res.lengths <= 60))
    summary = res.summary()
    assert 0.0 <= summary["success_probability"] <= 1.0
    assert summary["ratio_reaching"] + summary["ratio_falling"] + summary["ratio_timeout"] == \
        pytest.approx(1.0)


@settings(max_examples=30, deadline=None)
@given(env_id=st.sampled_from(["frozenlab/FrozenLake-v0", "frozenlab/FrozenLake10x10-v0",
                               "frozenlab/FrozenLakeValid-v0", "frozenlab/FrozenLakeSlippery-v0"]),
       actions=st.lists(st.integers(0, 3), min_size=1, max_size=300), seed=st.integers(0, 1000))
def test_random_action_sequences_keep_invariants(env_id, actions, seed):
    env = gym.make(env_id).unwrapped
    obs, info = env.reset(seed=seed)
    valid_mode = env.model.actions == "valid"
    for a in actions:
        assert env.observation_space.contains(obs)
        if valid_mode and not info["action_mask"][a]:
            # Not offered, yet accepted (Gymnasium's contract): the robot stays in place, an
            # ordinary step with the step reward.
            before = obs
            obs, r, term, trunc, info = env.step(a)
            assert obs == before and not term and info["invalid_action"] is True
            assert r == env.model.rewards[2]
        else:
            obs, r, term, trunc, info = env.step(a)
        if term or trunc:
            with pytest.raises(gym.error.ResetNeeded):
                env.step(0)
            obs, info = env.reset()
