"""FrozenLakeEnv: Gymnasium's own checker (unpatched, warnings as errors) on every variant and
registered id, the contract of reset/step, valid actions, determinism, pickling."""

from __future__ import annotations

import itertools
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.utils.passive_env_checker import env_render_passive_checker

import frozenlab
from frozenlab import FrozenLakeEnv, LakeMap, TabularModel
from frozenlab.env import VARIANTS, register_envs
from frozenlab.step_limit import default_max_steps

REWARDS = ["original", "reshaped", (2.0, -3.0, -0.5)]
ACTIONS = ["all", "valid"]
MAPS = ["4x4", "10x10"]
SLIPS = [0.0, 0.2, 2.0 / 3.0]
VARIANT_GRID = list(itertools.product(REWARDS, ACTIONS, MAPS, SLIPS))
FROZENLAB_IDS = sorted(k for k in gym.registry if k.startswith("frozenlab/"))


def _strict_check(env, **kwargs) -> None:
    """Gymnasium's check_env, as shipped, on the env behind ``env`` (made by gym.make, so it
    has its spec), with every warning an error; then the wrapped env of gym.make (Gymnasium's
    passive checker and order enforcing) stepped with actions sampled from the whole action
    space, warnings still errors."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, **kwargs)
        env.action_space.seed(0)
        env.reset(seed=0)
        for _ in range(300):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()


@pytest.mark.parametrize(("rewards", "actions", "map_name", "slip"), VARIANT_GRID,
                         ids=lambda v: str(v).replace(" ", ""))
def test_check_env_every_variant(rewards, actions, map_name, slip):
    env = gym.make("frozenlab/FrozenLake-v0", map=map_name, rewards=rewards, actions=actions,
                   slip=slip)
    _strict_check(env, skip_render_check=True)
    for mode in ("rgb_array", "ansi"):
        drawn = FrozenLakeEnv(map=map_name, rewards=rewards, actions=actions, slip=slip,
                              render_mode=mode)
        drawn.reset(seed=0)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            env_render_passive_checker(drawn)


def test_every_variant_is_registered():
    assert set(VARIANTS) <= set(FROZENLAB_IDS)
    assert "frozenlab/FrozenLake-v0" in FROZENLAB_IDS


@pytest.mark.parametrize("env_id", FROZENLAB_IDS)
@pytest.mark.parametrize("render_mode", [None, "rgb_array", "ansi"])
def test_check_env_every_registered_spec(env_id, render_mode):
    env = gym.make(env_id, render_mode=render_mode)
    _strict_check(env, skip_render_check=True)
    if render_mode is not None:
        env.reset(seed=0)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            env_render_passive_checker(env.unwrapped)


@pytest.mark.display
@pytest.mark.parametrize("env_id", FROZENLAB_IDS)
def test_check_env_every_registered_spec_all_render_modes(env_id, display):
    """The full checker: it also makes each spec in every declared render mode, "human" (the
    tkinter window) included."""
    env = gym.make(env_id, render_mode="rgb_array")
    _strict_check(env)
    env.close()


def test_checker_scenario_valid_actions_action_sampled_before_reset():
    """What check_step_determinism does: seed the action space, sample, then reset and step.
    The sample may be invalid in the start state (0 left, here); the step is then an ordinary
    one that leaves the robot in place."""
    env = gym.make("frozenlab/FrozenLakeValid-v0").unwrapped
    env.action_space.seed(123)
    drawn = {env.action_space.sample() for _ in range(200)}
    assert drawn == {0, 1, 2, 3}  # the plain Discrete(4): invalid actions too
    env.reset(seed=123)
    first = env.step(0)
    env.reset(seed=123)
    assert data_equivalence(first, env.step(0), exact=True)
    assert first[:4] == (0, 0.0, False, False) and first[4]["invalid_action"] is True


@pytest.mark.parametrize("env_id", FROZENLAB_IDS)
def test_registered_spec_has_no_time_limit_and_env_truncates_itself(env_id):
    spec = gym.spec(env_id)
    assert spec.max_episode_steps is None
    env = gym.make(env_id)
    n = env.observation_space.n
    assert env.unwrapped.max_steps == default_max_steps(n)
    assert env.unwrapped.max_steps == {16: 100, 100: 200}[n]


def test_register_envs_is_idempotent():
    before = dict(gym.registry)
    assert register_envs() == []
    assert register_envs() == []
    assert dict(gym.registry).keys() == before.keys()
    assert frozenlab.FrozenLakeEnv is FrozenLakeEnv


@pytest.mark.parametrize("env_id", FROZENLAB_IDS)
def test_same_seed_same_episodes(env_id):
    def rollout(seed):
        env = gym.make(env_id)
        env.action_space.seed(seed)
        out = []
        obs, _ = env.reset(seed=seed)
        for _ in range(300):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            out.append((obs, r, term, trunc, info["prob"]))
            if term or trunc:
                obs, _ = env.reset()
                out.append(("reset", obs))
        return out

    assert rollout(7) == rollout(7)
    if "Slippery" in env_id:
        assert rollout(7) != rollout(8)


@pytest.mark.parametrize("env_id", FROZENLAB_IDS)
def test_pickle_mid_episode(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=3)
    env.step(int(env.valid_actions()[0]))
    copy = pickle.loads(pickle.dumps(env))
    assert (copy.s, copy.steps, copy.lake, copy.trajectory) == (
        env.s, env.steps, env.lake, env.trajectory)
    for _ in range(5):
        if env.done:
            break
        a = int(env.valid_actions()[-1])
        assert data_equivalence(env.step(a), copy.step(a), exact=True)


def test_pickle_round_trip_steps_identically():
    env = FrozenLakeEnv(map="10x10", slip=2 / 3)
    env.reset(seed=11)
    for a in (1, 2, 1):
        env.step(a)
    copy = pickle.loads(pickle.dumps(env))
    for a in (2, 2, 1, 1, 0, 3):
        if env.done:
            break
        assert env.step(a) == copy.step(a)


def test_reset_and_step_contract():
    env = FrozenLakeEnv()
    assert env.observation_space == gym.spaces.Discrete(16)
    assert env.action_space == gym.spaces.Discrete(4)
    obs, info = env.reset(seed=0)
    assert obs == 0 and info == {"prob": 1.0}
    obs, reward, term, trunc, info = env.step(1)  # down onto ice
    assert (obs, reward, term, trunc, info) == (4, 0.0, False, False, {"prob": 1.0})
    assert isinstance(obs, int) and isinstance(reward, float)
    obs, reward, term, trunc, _ = env.step(2)  # right into the hole at (1, 1)
    assert (obs, reward, term, trunc) == (5, -1.0, True, False)
    assert env.outcome == "hole"
    with pytest.raises(ResetNeeded, match="after the episode ended in state 5"):
        env.step(0)
    env.reset()
    for a in (1, 1, 2, 1, 2, 2):
        obs, reward, term, trunc, _ = env.step(a)
    assert (obs, reward, term, trunc) == (15, 1.0, True, False)
    assert env.outcome == "goal"


def test_outcome_of_a_model_without_a_lake():
    env = FrozenLakeEnv(model=TabularModel.from_gymnasium(gym.make("CliffWalking-v1")))
    env.reset(seed=0)
    assert env.outcome is None
    assert env.step(2)[2] is False  # from the start, right steps into the cliff: back to start
    assert env.s == 36 and env.outcome is None


def test_step_before_reset_is_an_error():
    with pytest.raises(ResetNeeded, match="before reset"):
        FrozenLakeEnv().step(0)


def test_truncates_at_its_own_limit():
    env = FrozenLakeEnv(max_steps=3)
    env.reset(seed=0)
    assert env.step(0)[2:4] == (False, False)
    assert env.step(0)[2:4] == (False, False)
    assert env.step(0)[2:4] == (False, True)
    assert env.outcome == "timeout"
    with pytest.raises(ResetNeeded):
        env.step(0)
    # A TimeLimit from make() sits on top; the shorter limit wins.
    wrapped = gym.make("frozenlab/FrozenLake-v0", max_episode_steps=2)
    wrapped.reset(seed=0)
    wrapped.step(0)
    assert wrapped.step(0)[3] is True


def test_terminating_step_at_the_limit_is_not_truncated():
    env = FrozenLakeEnv(max_steps=2)
    env.reset(seed=0)
    env.step(1)
    assert env.step(2)[2:4] == (True, False)


@pytest.mark.parametrize("bad", [4, -1, 1.0, "1", None, True, np.array([1])])
def test_action_outside_the_space(bad):
    env = FrozenLakeEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"not in the action space Discrete\(4\).*state 0"):
        env.step(bad)


def test_numpy_integer_actions_are_accepted():
    env = FrozenLakeEnv()
    env.reset(seed=0)
    assert env.step(np.int64(1))[0] == 4
    assert env.step(np.array(1))[0] == 8


def test_valid_actions_mode():
    env = FrozenLakeEnv(actions="valid")
    obs, info = env.reset(seed=0)
    assert obs == 0 and info.keys() == {"prob", "action_mask"}
    np.testing.assert_array_equal(info["action_mask"], [0, 1, 1, 0])
    assert info["action_mask"].dtype == np.int8
    np.testing.assert_array_equal(env.valid_actions(), [1, 2])
    np.testing.assert_array_equal(env.valid_actions(5), [0, 1, 2, 3])
    np.testing.assert_array_equal(env.valid_actions(15), [0, 3])
    obs, _, _, _, info2 = env.step(2)
    assert obs == 1 and info2["invalid_action"] is False
    np.testing.assert_array_equal(info2["action_mask"], [1, 1, 1, 0])
    assert info2["action_mask"] is not info["action_mask"]
    info2["action_mask"][:] = 0  # the caller may write to it: the env's mask is unharmed
    np.testing.assert_array_equal(env.action_mask(), [1, 1, 1, 0])


@pytest.mark.parametrize(("rewards", "step_reward"),
                         [("original", 0.0), ("reshaped", -0.01), ((2.0, -3.0, -0.5), -0.5)])
@pytest.mark.parametrize("slip", [0.0, 0.2, 2 / 3])
def test_invalid_action_is_an_ordinary_step_in_place(rewards, step_reward, slip):
    """With actions="valid", an action off the grid leaves the robot in place (even on a
    slippery lake), gets the step reward, counts toward the step limit and is not terminal."""
    env = FrozenLakeEnv(actions="valid", rewards=rewards, slip=slip, max_steps=3)
    _, info = env.reset(seed=0)
    for k, a in enumerate((0, 3, 0)):  # left and up from the top-left corner
        assert info["action_mask"][a] == 0
        obs, reward, terminated, truncated, info = env.step(a)
        assert (obs, reward, terminated, truncated) == (0, step_reward, False, k == 2)
        assert info["invalid_action"] is True and info["prob"] == 1.0
        np.testing.assert_array_equal(info["action_mask"], [0, 1, 1, 0])
    assert env.steps == 3 and env.done and env.outcome == "timeout"
    assert env.trajectory == [0, 0, 0, 0]
    with pytest.raises(ResetNeeded):
        env.step(1)
    # Many seeds: never a slide, whatever the slip.
    for seed in range(50):
        env.reset(seed=seed)
        assert env.step(0)[0] == 0


@pytest.mark.parametrize("bad", [4, 7, -1, 1.0, 0.5, "1", None, True, np.array([1])])
def test_valid_mode_still_rejects_actions_outside_the_space(bad):
    env = FrozenLakeEnv(actions="valid")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"^action .*not in the action space Discrete\(4\)"):
        env.step(bad)
    assert env.steps == 0


def test_an_action_not_offered_steps_as_the_model_says():
    """The env's dynamics are its model's, for actions not offered too: a Gymnasium table with
    a mask laid over it steps a masked action by the table (here the bump into the edge)."""
    import dataclasses

    base = TabularModel.from_gymnasium(gym.make("FrozenLake-v1", is_slippery=False))
    lake_model = TabularModel.from_lake("4x4", actions="valid")
    masked = dataclasses.replace(base, valid=lake_model.valid.copy(), actions="valid")
    env = FrozenLakeEnv(model=masked)
    obs, info = env.reset(seed=0)
    assert obs == 0 and not info["action_mask"][0]
    obs, r, term, trunc, info = env.step(0)  # left, off the grid: not offered
    assert (obs, r, term, trunc, info["invalid_action"]) == (0, 0.0, False, False, True)
    assert masked.to_gymnasium_P() == env.P


def test_valid_mode_action_space_is_plain_discrete_and_masks_sample_valid_actions():
    """The action space is the standard Discrete(4): sample() draws any action, invalid ones
    included; sample(mask=info["action_mask"]) draws only valid ones, as with Taxi."""
    env = FrozenLakeEnv(map="10x10", actions="valid")
    assert type(env.action_space) is gym.spaces.Discrete
    assert env.action_space == gym.spaces.Discrete(4)
    env.action_space.seed(0)
    _, info = env.reset(seed=0)
    unmasked, masked = set(), set()
    for _ in range(500):
        unmasked.add(int(env.action_space.sample()))
        a = env.action_space.sample(mask=info["action_mask"])
        assert env.model.valid[env.s, a]
        masked.add(int(a))
        _, _, term, trunc, info = env.step(a)
        assert info["invalid_action"] is False
        if term or trunc:
            _, info = env.reset()
    assert unmasked == masked == {0, 1, 2, 3}
    env.reset(seed=0)  # at the start only down and right are valid
    starts = {int(env.action_space.sample(mask=env.action_mask())) for _ in range(100)}
    assert starts == {1, 2}


def test_all_actions_mode_has_no_mask_and_bumps_stay_put():
    env = FrozenLakeEnv()
    _, info = env.reset(seed=0)
    assert "action_mask" not in info
    np.testing.assert_array_equal(env.valid_actions(), [0, 1, 2, 3])
    assert env.step(0)[0] == 0 and env.step(3)[0] == 0


def test_map_forms_and_model_argument(tmp_path):
    rows = ["SFFF", "FHFH", "FFFH", "HFFG"]
    f = tmp_path / "lake.txt"
    f.write_text("\n".join(rows))
    for spec in ("4x4", rows, LakeMap.parse(rows), str(f), "\n".join(rows)):
        assert FrozenLakeEnv(map=spec).lake == LakeMap.builtin("4x4")
    model = TabularModel.from_lake("10x10", rewards="reshaped")
    env = FrozenLakeEnv(model=model)
    assert env.model is model and env.observation_space.n == 100
    with pytest.raises(ValueError, match="either model= or map=, rewards="):
        FrozenLakeEnv(map="10x10", rewards="reshaped", model=model)


def test_model_from_another_gymnasium_env():
    taxi = TabularModel.from_gymnasium(gym.make("Taxi-v4"))
    env = FrozenLakeEnv(model=taxi)
    assert env.action_space.n == 6 and env.observation_space.n == 500
    check_env(env, skip_render_check=True)
    with pytest.raises(ValueError, match="no lake map to draw"):
        FrozenLakeEnv(model=taxi, render_mode="rgb_array")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"map": "5x5"}, "not a built-in map"),
        ({"rewards": "big"}, "rewards"),
        ({"actions": "some"}, "actions"),
        ({"slip": 1.5}, "slip"),
        ({"render_mode": "rgb"}, "render_mode"),
        ({"max_steps": 0}, "max_steps"),
        ({"cell": 2}, "cell"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FrozenLakeEnv(**kwargs)


def test_trajectory_follows_the_episode():
    env = FrozenLakeEnv()
    env.reset(seed=0)
    env.step(1)
    env.step(1)
    assert env.trajectory == [0, 4, 8]
    env.reset()
    assert env.trajectory == [0]


def test_docstring_has_gymnasium_sections():
    doc = FrozenLakeEnv.__doc__
    for section in ("Description", "Action Space", "Observation Space", "Starting State",
                    "Rewards", "Episode End", "Information", "Arguments", "Version History"):
        assert f"## {section}" in doc
    assert FrozenLakeEnv.metadata == {"render_modes": ["human", "ansi", "rgb_array"],
                                      "render_fps": 4}
