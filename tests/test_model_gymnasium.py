"""The model and the env against Gymnasium's own FrozenLake-v1 (an independent oracle)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.toy_text.frozen_lake import MAPS

from frozenlab import FrozenLakeEnv, TabularModel

ORIGINAL = (1, -1, 0)  # Gymnasium's reward_schedule for the report's rewards


def _gym_P(**kwargs):
    return gym.make("FrozenLake-v1", reward_schedule=ORIGINAL, **kwargs).unwrapped.P


def _assert_same_table(ours, theirs, *, exact: bool):
    assert ours.keys() == theirs.keys()
    for s in theirs:
        assert ours[s].keys() == theirs[s].keys()
        for a in theirs[s]:
            mine, gyms = ours[s][a], theirs[s][a]
            assert len(mine) == len(gyms), (s, a)
            for (p, s2, r, t), (gp, gs2, gr, gt) in zip(mine, gyms, strict=True):
                assert (s2, r, t) == (gs2, gr, gt), (s, a)
                assert p == gp if exact else math.isclose(p, gp, rel_tol=1e-12), (s, a, p, gp)


@pytest.mark.parametrize("map_name", ["4x4", "8x8"])
def test_deterministic_model_equals_gymnasium_exactly(map_name):
    ours = TabularModel.from_lake(MAPS[map_name]).to_gymnasium_P()
    theirs = _gym_P(map_name=map_name, is_slippery=False)
    assert ours == theirs
    _assert_same_table(ours, theirs, exact=True)


def test_builtin_4x4_is_gymnasium_4x4():
    assert TabularModel.from_lake("4x4").to_gymnasium_P() == _gym_P(is_slippery=False)


@pytest.mark.parametrize("map_name", ["4x4", "8x8"])
def test_slippery_model_matches_gymnasium(map_name):
    ours = TabularModel.from_lake(MAPS[map_name], slip=2 / 3).to_gymnasium_P()
    _assert_same_table(ours, _gym_P(map_name=map_name, is_slippery=True), exact=False)


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("FrozenLake-v1", {}),
        ("FrozenLake-v1", {"is_slippery": False}),
        ("FrozenLake8x8-v1", {}),
        ("CliffWalking-v1", {}),
        ("Taxi-v4", {}),
    ],
)
def test_from_gymnasium_round_trips(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    model = TabularModel.from_gymnasium(env)
    assert model.to_gymnasium_P() == env.unwrapped.P


@pytest.mark.parametrize("map_name", ["4x4", "8x8"])
@pytest.mark.parametrize("slippery", [False, True])
def test_env_steps_like_gymnasium_frozenlake(map_name, slippery):
    """Random action sequences give the same observations, rewards, terminations and
    probabilities. The env draws one uniform number per reset and per step and picks the
    outcome as Gymnasium's categorical_sample does, so with equal seeds even the slippery
    lakes agree step for step."""
    theirs = gym.make("FrozenLake-v1", map_name=map_name, is_slippery=slippery,
                      reward_schedule=ORIGINAL).unwrapped
    ours = FrozenLakeEnv(map=MAPS[map_name], slip=2 / 3 if slippery else 0.0)
    actions = np.random.default_rng(2024).integers(0, 4, size=3000)
    assert ours.reset(seed=5)[0] == theirs.reset(seed=5)[0]
    for a in actions:
        o1, r1, t1, _, i1 = ours.step(int(a))
        o2, r2, t2, _, i2 = theirs.step(int(a))
        assert (o1, r1, t1) == (o2, r2, t2)
        assert math.isclose(i1["prob"], i2["prob"], rel_tol=1e-12)
        if t1 or ours.done:
            assert ours.reset()[0] == theirs.reset()[0]
