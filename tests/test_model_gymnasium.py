"""The model and the env against Gymnasium's own FrozenLake-v1 (an independent oracle)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.toy_text.frozen_lake import MAPS

from frozenlab import FrozenLakeEnv, LakeMap, TabularModel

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


# ---------------------------------------------------------------------------- the env's P
TEN = LakeMap.builtin("10x10").rows
LAKES = {"4x4": MAPS["4x4"], "10x10": list(TEN)}
SCHEDULES = {"original": ORIGINAL, "reshaped": (10, -1, -0.01)}


def _by_next_state(entries) -> dict[int, tuple[float, float, bool]]:
    """``P[s][a]`` as {next state: (total probability, reward, terminated)}: the outcome
    order and the splitting of one next state over several outcomes do not matter."""
    out: dict[int, tuple[float, float, bool]] = {}
    for p, s2, r, t in entries:
        s2, r, t = int(s2), float(r), bool(t)
        if s2 in out:
            q, r0, t0 = out[s2]
            assert (r0, t0) == (r, t), "one next state with two rewards or terminations"
            out[s2] = (q + p, r, t)
        else:
            out[s2] = (float(p), r, t)
    return out


def _assert_same_P(ours, theirs, skip=lambda s, a: False):
    assert ours.keys() == theirs.keys()
    for s in theirs:
        assert ours[s].keys() == theirs[s].keys()
        for a in theirs[s]:
            if skip(s, a):
                continue
            mine, gyms = _by_next_state(ours[s][a]), _by_next_state(theirs[s][a])
            assert mine.keys() == gyms.keys(), (s, a, mine, gyms)
            for s2, (p, r, t) in mine.items():
                gp, gr, gt = gyms[s2]
                assert abs(p - gp) <= 1e-12, (s, a, s2, p, gp)
                assert (r, t) == (gr, gt), (s, a, s2)


@pytest.mark.parametrize("lake", sorted(LAKES))
@pytest.mark.parametrize("slippery", [False, True])
@pytest.mark.parametrize("rewards", sorted(SCHEDULES))
def test_env_P_equals_gymnasium_P(lake, slippery, rewards):
    rows = LAKES[lake]
    env = FrozenLakeEnv(map=rows, rewards=rewards, slip=2 / 3 if slippery else 0.0)
    theirs = gym.make("FrozenLake-v1", desc=rows, is_slippery=slippery,
                      reward_schedule=SCHEDULES[rewards]).unwrapped.P
    table = env.P
    _assert_same_P(table, theirs)
    assert table == env.model.to_gymnasium_P()  # with all actions, P is the model's table


@pytest.mark.parametrize("lake", sorted(LAKES))
@pytest.mark.parametrize("slippery", [False, True])
@pytest.mark.parametrize("rewards", sorted(SCHEDULES))
def test_env_P_with_valid_actions(lake, slippery, rewards):
    """Valid actions (and every action of a terminal state) as Gymnasium's table; an invalid
    action in a non-terminal state stays in place with the step reward, not terminal."""
    rows = LAKES[lake]
    env = FrozenLakeEnv(map=rows, rewards=rewards, actions="valid",
                        slip=2 / 3 if slippery else 0.0)
    theirs = gym.make("FrozenLake-v1", desc=rows, is_slippery=slippery,
                      reward_schedule=SCHEDULES[rewards]).unwrapped.P
    model = env.model
    invalid = ~model.valid & ~model.terminal[:, None]
    assert invalid.any()
    _assert_same_P(env.P, theirs, skip=lambda s, a: invalid[s, a])
    step_reward = float(SCHEDULES[rewards][2])
    for s, a in zip(*np.nonzero(invalid), strict=True):
        assert env.P[s][a] == [(1.0, int(s), step_reward, False)]
    # The env's table is the model's: the model holds the same in-place step for an action
    # not offered, so learners, planner and env read one set of dynamics.
    assert model.to_gymnasium_P() == env.P


def test_env_P_is_computed_on_first_use_and_kept():
    env = FrozenLakeEnv(map="10x10", actions="valid")
    assert "P" not in vars(env)
    table = env.P
    assert env.P is table and "P" in vars(env)
    made = gym.make("frozenlab/FrozenLakeValid-v0").unwrapped.P
    assert made == FrozenLakeEnv(actions="valid").P
    plain = gym.make("frozenlab/FrozenLake-v0").unwrapped.P
    assert plain == _gym_P(is_slippery=False)
    # TabularModel.from_gymnasium reads a frozenlab env's P like any toy-text env's.
    again = TabularModel.from_gymnasium(FrozenLakeEnv(slip=2 / 3))
    _assert_same_P(again.to_gymnasium_P(), _gym_P(is_slippery=True))


@pytest.mark.parametrize(("lake", "slip", "rewards"),
                         [("4x4", 0.0, "original"), ("4x4", 2 / 3, "reshaped"),
                          ("10x10", 0.2, "reshaped"), ("10x10", 0.0, "original")])
def test_valid_env_random_actions_follow_P(lake, slip, rewards):
    """Random actions from the whole space: every step is an outcome of ``P[s][a]`` with its
    probability in ``info``; an invalid action (by the mask the previous step returned) stays
    in place with the step reward and says so; truncation at the env's limit; and the
    frequencies of next states are those of P."""
    env = FrozenLakeEnv(map=lake, actions="valid", slip=slip, rewards=rewards, max_steps=40)
    P, model = env.P, env.model
    step_reward = model.rewards[2]
    rng = np.random.default_rng(7)
    s, info = env.reset(seed=7)
    counts: dict[tuple[int, int], dict[int, int]] = {}
    n_invalid = 0
    for _ in range(5000):
        a = int(rng.integers(4))
        was_valid = bool(info["action_mask"][a])
        s2, r, term, trunc, info = env.step(a)
        assert info["invalid_action"] is (not was_valid)
        assert info["invalid_action"] is (not model.valid[s, a])
        if not was_valid:
            n_invalid += 1
            assert (s2, r, term, info["prob"]) == (s, step_reward, False, 1.0)
            assert P[s][a] == [(1.0, s, step_reward, False)]
        outcomes = [(p, n, rr, t) for p, n, rr, t in P[s][a] if n == s2]
        assert outcomes and all((rr, t) == (r, term) for _, _, rr, t in outcomes)
        assert any(math.isclose(p, info["prob"], rel_tol=1e-12) for p, *_ in outcomes)
        np.testing.assert_array_equal(info["action_mask"], model.valid[s2].astype(np.int8))
        assert trunc is (not term and env.steps == 40)
        counts.setdefault((s, a), {}).setdefault(s2, 0)
        counts[(s, a)][s2] += 1
        s = s2
        if term or trunc:
            s, info = env.reset()
    assert n_invalid > 300
    for (s, a), seen in counts.items():
        n = sum(seen.values())
        if n < 200:
            continue
        expected = _by_next_state(P[s][a])
        for s2 in set(seen) | set(expected):
            assert abs(seen.get(s2, 0) / n - expected.get(s2, (0.0,))[0]) < 0.1, (s, a, s2)
