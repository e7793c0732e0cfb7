"""The defaults: one table that a study file, train(), frozenlab train and the plain boxes all
read (the same run from each, bit for bit), the rule as documented, the rule before it that old
study files pin, the default training length per lake, and that they find a correct policy in
most seeds on both built-in lakes, in the three environments, for every TD learner
(docs/defaults.md has the sweep they were chosen from)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from frozenlab import LakeMap, plain, train
from frozenlab.cli import main
from frozenlab.defaults import DEFAULTS, RULES, default_episodes, train_defaults
from frozenlab.maps import MapError
from frozenlab.schedules import Schedule
from frozenlab.study import BUILTIN_STUDIES, builtin_study_path
from frozenlab.study.config import parse_study, read_study, run_id, train_kwargs
from helpers import assert_same_bits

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


def test_rule_1_is_the_rule_before_unchanged():
    """Study files with ``defaults = 1`` keep the rule their run ids were made of."""
    for n in (1, 7, 3000, 50_000):
        assert train_defaults("mc", n, rule=1) == {
            "gamma": 0.99, "epsilon": Schedule.linear(1.0, 0.01, max(1, n // 2)),
            "alpha": Schedule.linear(0.5, 0.05, n), "q_init": 0.0}
    with pytest.raises(ValueError, match="defaults: expected one of 1, 2 .* got 3"):
        train_defaults("mc", 10, rule=3)


# A study file that writes two values and leaves the rest out (the example).
TWO_VALUES = """
seeds = [0, 5]
algorithms = ["sarsa", "mc", "double_q"]
[[lakes]]
map = "4x4"
episodes = 300
{protocol}
[environments]
original = {{}}
slippery = {{ slip = 0.2 }}
[hyperparameters.default]
alpha = 0.1
epsilon = "linear:1:0.01:50%"
"""


@pytest.mark.parametrize("protocol", ["", 'max_steps = "none"'], ids=["limit", "no-limit"])
def test_a_study_run_is_the_train_call_given_what_the_file_wrote(protocol):
    """Every entry point fills what is left out from the one table: the study's stored run,
    train() given only the file's two values (and the lake, environment, seed and protocol),
    and the plain box, agree bit for bit (Q, outcomes, lengths, returns)."""
    study = parse_study(TWO_VALUES.format(protocol=protocol))
    assert study.defaults == 2
    limit = {"max_steps": None} if protocol else {}
    for config in study.runs:
        stored = train(**train_kwargs(config))  # what the runner computes for this run
        given = train(config["algorithm"], "4x4", episodes=300, seed=config["seed"],
                      alpha=0.1, epsilon="linear:1:0.01:50%", slip=config["slip"], **limit)
        assert stored.config == given.config
        assert_same_bits(stored, given)
        if config["algorithm"] == "sarsa" and config["slip"] == 0.0 and not protocol:
            box = plain.sarsa("4x4", episodes=300, seed=config["seed"], alpha=0.1,
                              epsilon="linear:1:0.01:50%")
            assert np.array_equal(box.q, stored.q)
            assert np.array_equal(box.outcomes, stored.outcomes)


def test_frozenlab_train_is_the_stored_run(capsys):
    study = parse_study(TWO_VALUES.format(protocol=""))
    config = next(c for c in study.runs if c["algorithm"] == "sarsa" and c["slip"] == 0.2
                  and c["seed"] == 5)
    stored = train(**train_kwargs(config)).summary()
    assert main(["train", "-a", "sarsa", "-n", "300", "--seed", "5", "--slip", "0.2",
                 "--alpha", "0.1", "--epsilon", "linear:1:0.01:50%", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    for key in ("ratio_reaching", "ratio_falling", "success_probability", "greedy_checks",
                "episodes_to_correct", "steps"):
        assert printed.get(key) == stored.get(key), key


@pytest.mark.parametrize("name", BUILTIN_STUDIES)
def test_every_builtin_study_gives_every_key(name):
    """No built-in study leaves a value to the defaults: it resolves to the same runs under
    either rule, so no change of the defaults can change its run ids."""
    text = Path(builtin_study_path(name)).read_text(encoding="utf-8")
    ids = [[run_id(r) for r in parse_study(text, defaults=rule).runs] for rule in RULES]
    assert ids[0] == ids[1] and len(ids[0]) > 0


def test_the_defaults_table_names_every_hyperparameter_a_study_may_leave_out():
    from frozenlab.study.grid import HYPERPARAMETERS

    assert set(HYPERPARAMETERS) | {"max_steps"} == set(DEFAULTS)
    assert read_study(builtin_study_path("common")).defaults == 2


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


def test_train_without_hyperparameters_uses_the_defaults():
    plain_run = train("double_q", "4x4", episodes=200, seed=4)
    explicit = train("double_q", "4x4", episodes=200, seed=4,
                     **train_defaults("double_q", 200))
    assert plain_run.config == explicit.config
    assert plain_run.q.tobytes() == explicit.q.tobytes()


def test_an_old_study_file_into_its_old_directory_resumes_if_pinned_else_is_refused(tmp_path):
    """A directory written under rule 1 by a file that leaves values out: the same file (no
    ``defaults`` key: today's rule) is refused in one line that names what changed and the
    ways out, and nothing in the directory changes; the file pinned with ``defaults = 1``
    resumes it (no run recomputed, a new seed added)."""
    from frozenlab.study.runner import run_study
    from frozenlab.study.store import StoreError

    old_file = "seeds = 1\nalgorithms = ['sarsa']\n[[lakes]]\nmap = '4x4'\nepisodes = 30\n"
    out = tmp_path / "old"
    run_study(parse_study("defaults = 1\n" + old_file), out, workers=1, progress=False)
    before = {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(StoreError) as info:
        run_study(parse_study(old_file), out, workers=1, progress=False)
    message = str(info.value)
    assert "\n" not in message
    assert "rule 1 of the defaults" in message and "add `defaults = 1`" in message
    assert "another --out" in message and "alpha" in message
    assert {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    report = run_study(parse_study("defaults = 1\nseeds = 2\n" + old_file.replace(
        "seeds = 1\n", "")), out, workers=1, progress=False)
    assert report.computed == 1 and report.skipped == 1


@pytest.mark.parametrize("value", ["3", "'1'", "true", "0"])
def test_a_bad_defaults_key_is_named_in_one_line(value):
    from frozenlab.study.checker import StudyError

    with pytest.raises(StudyError) as info:
        parse_study(f"defaults = {value}\n" + TWO_VALUES.format(protocol=""))
    (error,) = info.value.errors
    assert error.startswith("defaults: expected 1 or 2 (the rule that fills what the file "
                            "leaves out") and "\n" not in error
