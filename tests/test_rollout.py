"""Following a policy from the start (frozenlab.rollout): the one policy path of the drawing code,
the report's figures and the CLI, and sampled episodes stepped by the env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from frozenlab import FrozenLakeEnv, TabularModel, render, rollout
from frozenlab.report import figures
from frozenlab.rollout import policy_episode, policy_path

#: A greedy policy on 4x4 with the shortest path 0 → 4 → 8 → 9 → 13 → 14 → 15.
SHORTEST = np.array([1, 2, 1, 0, 1, 0, 1, 0, 2, 1, 1, 0, 0, 2, 2, 0])
SHORTEST_PATH = [0, 4, 8, 9, 13, 14, 15]


def test_one_implementation():
    """A policy's path is defined in rollout only: the pictures of the lake know no policy."""
    assert not hasattr(render, "policy_path") and not hasattr(render, "record_policy")
    assert rollout.record_policy.__module__ == rollout.policy_path.__module__ == "frozenlab.rollout"


def test_policy_path_to_goal_hole_and_loop():
    model = TabularModel.from_lake("4x4")
    assert policy_path(model, SHORTEST) == SHORTEST_PATH
    right = np.full(16, 2)
    assert policy_path(model, right) == [0, 1, 2, 3, 3]  # bumps the edge: stays in 3
    down_then_right = np.array([2, 1] + [0] * 14)
    assert policy_path(model, down_then_right) == [0, 1, 5]  # into the hole at 5
    loop = np.zeros(16, dtype=int)
    loop[0], loop[1] = 2, 0
    assert policy_path(model, loop) == [0, 1, 0]
    assert policy_path(model, right, max_len=2) == [0, 1, 2]
    assert policy_path(model, right, max_len=np.int64(1)) == [0, 1]
    assert policy_path(FrozenLakeEnv(), SHORTEST) == SHORTEST_PATH
    assert policy_path("4x4", SHORTEST) == SHORTEST_PATH
    assert policy_path(gym.make("FrozenLake-v1", is_slippery=False), SHORTEST) == SHORTEST_PATH


@pytest.mark.parametrize("slip", [0.2, 2 / 3])
def test_policy_path_on_a_slippery_lake_is_the_path_of_intended_moves(slip):
    slippery = TabularModel.from_lake("10x10", slip=slip)
    plain = TabularModel.from_lake("10x10")
    rng = np.random.default_rng(0)
    for _ in range(200):
        pi = rng.integers(0, 4, size=100)
        path = policy_path(slippery, pi)
        assert path == policy_path(plain, pi) == policy_path(FrozenLakeEnv(map="10x10",
                                                                           slip=slip), pi)
        # Each move is the intended one: the deterministic lake's next state.
        for s, s2 in zip(path[:-1], path[1:], strict=True):
            assert s2 == plain.next_state[s, pi[s], 0]
        end = path[-1]
        assert plain.terminal[end] or path.count(end) == 2 or len(path) == 101
    # Gymnasium's slippery FrozenLake-v1 (slip 2/3): the same intended path.
    assert policy_path(gym.make("FrozenLake-v1"), SHORTEST) == SHORTEST_PATH
    assert policy_path(TabularModel.from_lake("4x4", slip=slip), SHORTEST) == SHORTEST_PATH


def test_policy_path_of_q_learning_on_the_slippery_lake():
    """Issue #8's example: on slip 2/3 the greedy action at the start is left (the optimal
    slippery policy hugs the edge), so the intended path bumps the edge once: [0, 0]."""
    from frozenlab.training import train

    result = train("q_learning", "4x4", episodes=3000, seed=0, slip=2 / 3)
    policy = result.greedy_policy()
    assert policy[0] == 0
    assert policy_path(result.model, policy) == [0, 0]


@pytest.mark.parametrize("slip", [0.0, 2 / 3])
def test_policy_path_with_valid_actions_stays_in_place_on_an_invalid_action(slip):
    model = TabularModel.from_lake("4x4", actions="valid", slip=slip)
    left = np.zeros(16, dtype=int)  # left is invalid at the start (column 0)
    assert policy_path(model, left) == [0, 0]
    env = FrozenLakeEnv(model=model)
    env.reset(seed=0)
    assert env.step(0)[0] == 0  # as the env's step does


def test_policy_errors():
    model = TabularModel.from_lake("4x4")
    with pytest.raises(ValueError, match="^policy: expected 16 integer actions"):
        policy_path(model, SHORTEST[:5])
    with pytest.raises(ValueError, match="^policy: expected 16 integer actions"):
        policy_path(model, SHORTEST.astype(float))
    with pytest.raises(ValueError, match="^policy: state 2 has action 7, expected 0..3"):
        policy_path(model, np.array([1, 2, 7] + [0] * 13))
    cliff = TabularModel.from_gymnasium(gym.make("CliffWalking-v1", is_slippery=True))
    with pytest.raises(ValueError, match="^model: .* is stochastic"):
        policy_path(cliff, np.zeros(48, dtype=int))
    for bad in (0, -1, 2.5, "3", True):
        with pytest.raises(ValueError, match="^max_len: expected a positive integer or None"):
            policy_path(model, SHORTEST, max_len=bad)
    for bad in (5, None, 2.5, {}):
        with pytest.raises(ValueError, match="^model: expected a map name, a LakeMap"):
            policy_path(bad, SHORTEST)
    with pytest.raises(ValueError, match="^map 'nowhere': not a built-in map"):
        policy_path("nowhere", SHORTEST)


def test_policy_path_of_a_model_with_several_starts():
    """Taxi: deterministic moves, many start states; the path starts at the model's start
    state (the most likely one)."""
    taxi = TabularModel.from_gymnasium(gym.make("Taxi-v4"))
    path = policy_path(taxi, np.zeros(500, dtype=int))
    assert path[0] == taxi.start_state
    assert len(path) >= 2 and path[-1] in path[:-1]


# ---------------------------------------------------------------------------- episodes
def test_policy_episode_on_a_plain_lake_is_the_path():
    assert policy_episode(TabularModel.from_lake("4x4"), SHORTEST) == SHORTEST_PATH


def test_policy_episode_on_a_slippery_lake_steps_the_env():
    model = TabularModel.from_lake("4x4", slip=2 / 3)
    table = FrozenLakeEnv(model=model).P
    episodes = [policy_episode(model, SHORTEST, seed=seed) for seed in range(40)]
    assert episodes[3] == policy_episode(model, SHORTEST, seed=3)  # seeded
    assert len({tuple(e) for e in episodes}) > 5
    for states in episodes:
        assert states[0] == 0
        for s, s2 in zip(states[:-1], states[1:], strict=True):
            assert any(n == s2 and p > 0 for p, n, _, _ in table[s][SHORTEST[s]])
        assert model.terminal[states[-1]] or len(states) == 101
    # The same states as stepping the env by hand.
    env = FrozenLakeEnv(model=model)
    s, _ = env.reset(seed=5)
    by_hand = [s]
    while not env.done:
        s = env.step(int(SHORTEST[s]))[0]
        by_hand.append(s)
    assert policy_episode(model, SHORTEST, seed=5) == by_hand


def test_policy_episode_limits():
    always_left = np.zeros(16, dtype=int)  # never ends on its own
    assert len(policy_episode("4x4", always_left)) == 101  # the default limit, 100 moves
    assert len(policy_episode("4x4", always_left, max_steps=7)) == 8
    assert len(policy_episode(FrozenLakeEnv(max_steps=5), always_left)) == 6  # the env's own
    for kwargs, name in (({"max_steps": 0}, "max_steps"), ({"seed": -1}, "seed"),
                         ({"seed": 1.5}, "seed"), ({"max_steps": 2.0}, "max_steps")):
        with pytest.raises(ValueError, match=f"^{name}: expected"):
            policy_episode("4x4", always_left, **kwargs)


def test_record_policy_frames_follow_the_rollouts():
    slippery = TabularModel.from_lake("4x4", slip=2 / 3)
    frames = rollout.record_policy(slippery, SHORTEST, cell=8, seed=2)
    states = policy_episode(slippery, SHORTEST, seed=2)
    assert len(frames) == len(states)
    for frame, s in zip(frames, states, strict=True):
        np.testing.assert_array_equal(frame, render.lake_frame("4x4", robot=s, cell=8))
    plain = rollout.record_policy("4x4", np.full(16, 2), cell=8)
    assert len(plain) == len(policy_path("4x4", np.full(16, 2))) == 5
    with pytest.raises(ValueError, match="^model_or_env: expected a map name"):
        rollout.record_policy(3, SHORTEST)
    with pytest.raises(ValueError, match="^cell:"):
        rollout.record_policy("4x4", SHORTEST, cell=3)


# ---------------------------------------------------------------------------- the report
def png_of(data: bytes) -> str:
    import io

    from PIL import Image

    with Image.open(io.BytesIO(data)) as img:
        return img.format


def test_report_figures_draw_the_rollout_path():
    """The report's path figure and GIF: render.py's pictures of policy_path's states."""
    import io

    from PIL import Image

    model = TabularModel.from_lake("4x4", slip=2 / 3)
    path = policy_path(model, SHORTEST)
    assert path == SHORTEST_PATH
    picture = figures.paths_figure(model.lake, {"Q": path, "loop": [0, 1, 0]}, "paths", dpi=80)
    size, boxes = figures.paths_layout(model.lake, 2, dpi=80)
    assert picture.size == size == (512, 328) and picture.mode == "RGB"
    pixels = np.asarray(picture).astype(int)

    def at(box, r, c):  # the pixel at the centre of cell (r, c) of a panel, or between cells
        left, top, right, bottom = box
        return pixels[round(top + (r + 0.5) * (bottom - top) / 4),
                      round(left + (c + 0.5) * (right - left) / 4)]

    def red(p):
        return p[0] > 180 and p[1] < 90 and p[2] < 90

    for box, states in ((boxes[0], SHORTEST_PATH), (boxes[1], [0, 1, 0])):
        for s0, s1 in zip(states[:-1], states[1:], strict=True):  # each move's arrow
            (r0, c0), (r1, c1) = divmod(s0, 4), divmod(s1, 4)
            assert red(at(box, (r0 + r1) / 2, (c0 + c1) / 2)), (box, s0, s1)
        for r, c in ((1, 1), (1, 3), (2, 3), (3, 0)):  # the holes
            assert (at(box, r, c) < 40).all()
        assert (at(box, 0, 3) > 230).all()  # ice off both paths
    # the labels and the title: dark pixels above the panels only where text is drawn
    assert (pixels[:boxes[0][1] - 2] < 100).any()
    assert png_of(figures.render_job("paths", {"lake": model.lake, "paths": {"Q": path},
                                               "title": "t"}, dpi=40)[0]) == "PNG"
    gif = figures.policy_gif(model, SHORTEST, cell=16)
    with Image.open(io.BytesIO(gif)) as img:
        assert img.n_frames == len(SHORTEST_PATH)
        img.seek(2)
        np.testing.assert_array_equal(np.asarray(img.convert("RGB")),
                                      render.lake_frame(model.lake, robot=8, cell=16))


@pytest.mark.parametrize("actions", ["all", "valid"])
def test_the_three_walks_along_a_policy_agree(actions):
    """The kernels' compiled greedy walk (the trace's last greedy length), rollout's path from
    the start and planning's walk of every state's chain measure the same path: three walks,
    each kept for its own job (docs/design.md)."""
    from frozenlab.planning import evaluate_policy
    from frozenlab.training import train

    checked = {"reaches": 0, "does not": 0}
    for algorithm in ("q_learning", "sarsa", "mc"):
        for episodes in (5, 40, 400):
            result = train(algorithm, "4x4", episodes=episodes, seed=episodes, actions=actions)
            policy = result.greedy_policy()
            path = policy_path(result.model, policy)
            kernel = int(result.greedy_lengths[-1])
            walk = evaluate_policy(result.model, policy, 0.9, method="walk")
            if path[-1] == 15:  # the goal of the 4x4 lake
                assert kernel == len(path) - 1 == walk.expected_steps_start
                checked["reaches"] += 1
            else:
                assert kernel == -1 and walk.success_start == 0.0
                checked["does not"] += 1
    assert min(checked.values()) > 0, checked
