"""The defaults of train(): the rule as documented, the default training length per lake, and
that they find a correct policy in most seeds on both built-in lakes, in the three
environments, for every TD learner (docs/defaults.md has the sweep they were chosen from)."""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np
import pytest

from frozenlab import LakeMap, train
from frozenlab.defaults import default_episodes, default_hyperparameters, train_defaults
from frozenlab.maps import MapError
from frozenlab.schedules import Schedule

TD = ["sarsa", "q_learning", "expected_sarsa", "double_q"]
ENVIRONMENTS = {"original": ("original", "all"), "reshaped": ("reshaped", "all"),
                "valid": ("original", "valid")}
SEEDS = range(8)
#: (row, col) steps of LEFT, DOWN, RIGHT, UP, written here from the lake's geometry.
STEPS = {0: (0, -1), 1: (1, 0), 2: (0, 1), 3: (-1, 0)}


def walk_reaches_goal(rows, policy) -> bool:
    """Follow ``policy`` (one action per cell, row-major) from S on the grid ``rows`` with
    deterministic moves (a move off the lake stays put); True when it steps onto G, False on
    a hole or after as many moves as there are cells (a loop)."""
    nrows, ncols = len(rows), len(rows[0])
    r, c = next((i, row.index("S")) for i, row in enumerate(rows) if "S" in row)
    for _ in range(nrows * ncols):
        dr, dc = STEPS[int(policy[r * ncols + c])]
        r, c = min(max(r + dr, 0), nrows - 1), min(max(c + dc, 0), ncols - 1)
        if rows[r][c] == "G":
            return True
        if rows[r][c] == "H":
            return False
    return False


@pytest.mark.parametrize("episodes,half", [(1, 1), (2, 1), (3, 1), (3000, 1500),
                                           (20_001, 10_000), (50_000, 10_000)])
def test_the_rule_as_documented(episodes, half):
    hp = train_defaults("sarsa", episodes)
    assert set(hp) == {"gamma", "epsilon", "alpha", "q_init"}
    assert hp["gamma"] == 0.99 and hp["q_init"] == 1.0
    # ε: 1 at the first episode, linear to 0.01 at episode `half` (0-based), then 0.01;
    # `half` is half of training, at most 10,000
    k = np.arange(episodes + 5)
    by_hand = np.where(k < half, 1.0 + (0.01 - 1.0) * (k / half), 0.01)
    np.testing.assert_allclose(hp["epsilon"].values(episodes + 5), by_hand, rtol=0, atol=1e-15)
    assert hp["alpha"] == Schedule.constant(0.05)
    assert all(train_defaults(a, episodes) == hp for a in [*TD, "mc", "q-learning"])


@pytest.mark.parametrize("algorithm,episodes,needle", [
    ("ppo", 100, "algorithm: unknown 'ppo'"),
    ("sarsa", 0, "episodes: expected an integer >= 1, got 0"),
    ("sarsa", 2.5, "episodes: expected an integer >= 1, got 2.5"),
])
def test_bad_input_is_named(algorithm, episodes, needle):
    with pytest.raises(ValueError, match=needle):
        train_defaults(algorithm, episodes)


def test_the_rule_of_study_files_is_the_old_one_unchanged():
    """Study files that leave γ, ε or α out keep the rule their run ids were made of."""
    for n in (1, 7, 3000):
        assert default_hyperparameters("mc", n) == {
            "gamma": 0.99, "epsilon": Schedule.linear(1.0, 0.01, max(1, n // 2)),
            "alpha": Schedule.linear(0.5, 0.05, n)}


def test_default_episodes_per_lake(tmp_path):
    small = tmp_path / "3x3.txt"
    small.write_text("SFF\nFHF\nFFG\n")
    assert default_episodes("4x4") == default_episodes(str(small)) == 3000
    assert default_episodes("10x10") == default_episodes(LakeMap.builtin("8x8")) == 20_000
    assert default_episodes(["SFFFFFFF", "FFFFFFFG"]) == 3000  # 16 cells
    assert default_episodes(["SFFFFFFFF", "FFFFFFFFG"]) == 20_000  # 18 cells
    with pytest.raises(MapError, match="not a built-in map"):
        default_episodes("nowhere.txt")


def _successes(algorithm, lake, environment, seeds=SEEDS):
    """How many seeds end with a greedy policy that reaches the goal, checked by walking it on
    the lake's rows here, and that the summary calls correct."""
    episodes = {"4x4": 3000, "10x10": 20_000}[lake]
    rewards, actions = ENVIRONMENTS[environment]
    rows = list(LakeMap.builtin(lake).rows)
    found = 0
    for s in seeds:
        res = train(algorithm, lake, episodes=episodes, seed=s, rewards=rewards,
                    actions=actions, **train_defaults(algorithm, episodes))
        walked = walk_reaches_goal(rows, res.greedy_policy())
        assert walked == res.summary()["found_correct"]  # deterministic: correct = reaches
        found += walked
    return found


@pytest.mark.parametrize("environment", ENVIRONMENTS)
@pytest.mark.parametrize("algorithm", TD)
def test_defaults_work_on_4x4(algorithm, environment):
    assert _successes(algorithm, "4x4", environment) > len(SEEDS) / 2


@pytest.mark.slow
@pytest.mark.parametrize("environment", ENVIRONMENTS)
@pytest.mark.parametrize("algorithm", TD)
def test_defaults_work_on_10x10(algorithm, environment):
    assert _successes(algorithm, "10x10", environment) > len(SEEDS) / 2


@pytest.mark.slow
def test_the_old_rule_failed_where_the_new_one_works():
    """The case the defaults were changed for: SARSA on 10x10 with the original reward, 20,000
    episodes; the old rule (α 0.5 → 0.05 linear, Q starting at 0) finds no correct policy in
    seeds 0-2, the new one in all three."""
    n = 20_000
    old: dict[str, Any] = dict(gamma=0.99, epsilon=Schedule.linear(1.0, 0.01, n // 2),
               alpha=Schedule.linear(0.5, 0.05, n), q_init=0.0)
    rows = list(LakeMap.builtin("10x10").rows)
    for s in range(3):
        assert not walk_reaches_goal(
            rows, train("sarsa", "10x10", episodes=n, seed=s, **old).greedy_policy())
    assert _successes("sarsa", "10x10", "original", seeds=range(3)) == 3


_READS_Q_INIT = inspect.signature(train).parameters["q_init"].default is None


@pytest.mark.xfail(not _READS_Q_INIT, strict=True,
                   reason="train() reads train_defaults() once its q_init defaults to None")
def test_train_without_hyperparameters_uses_the_defaults():
    plain = train("double_q", "4x4", episodes=200, seed=4)
    explicit = train("double_q", "4x4", episodes=200, seed=4,
                     **train_defaults("double_q", 200))
    assert plain.config == explicit.config
    assert plain.q.tobytes() == explicit.q.tobytes()
