"""frozenlab train: the table, --json, --save; bad input gives one line and a non-zero exit."""

from __future__ import annotations

import json

import pytest

from frozenlab import train
from frozenlab.cli import main
from frozenlab.defaults import train_defaults
from frozenlab.training import TrainingResult
from helpers import assert_same_bits, one_line_error


def test_train_json_matches_the_api(capsys):
    assert main(["train", "-a", "sarsa", "--map", "4x4", "-n", "400", "--seed", "3", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    # the command line's defaults are train_defaults(), Q's start value included
    direct = train("sarsa", "4x4", episodes=400, seed=3,
                   **train_defaults("sarsa", 400)).summary()
    for key in ("ratio_reaching", "ratio_falling", "episodes_to_correct", "final_path_length",
                "success_probability", "steps"):
        assert printed[key] == direct[key]


def test_train_table_and_save(tmp_path, capsys):
    out = tmp_path / "run.npz"
    assert main(["train", "-a", "q-learning", "-n", "500", "--rewards", "reshaped",
                 "--actions", "valid", "--save", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ratio of reaching" in text and "Q-learning" in text
    loaded = TrainingResult.load(out)
    direct = train("q_learning", "4x4", episodes=500, seed=0, rewards="reshaped",
                   actions="valid", **train_defaults("q_learning", 500))
    assert_same_bits(loaded, direct)  # Q and every per-episode array, through the .npz
    assert loaded.config["actions"] == "valid"
    assert loaded.summary()["final_path_length"] == direct.summary()["final_path_length"]


@pytest.mark.parametrize("args,needle", [
    (["-a", "ppo"], "algorithm: unknown 'ppo'"),
    (["--map", "nowhere.txt"], "not a built-in map"),
    (["--episodes", "0"], "episodes: expected an integer >= 1"),
    (["--alpha", "2"], "alpha: value = 2 is outside"),
    (["--epsilon", "linear:1"], "needs 'end'"),
    (["--rewards", "1,2"], "--rewards: expected original, reshaped or GOAL,HOLE,STEP"),
    (["--actions", "some"], "--actions: expected all or valid"),
    (["--slip", "1.5"], "slip: expected a probability"),
    (["--save", "/nonexistent-dir/run.npz"], "does not exist"),
    (["--episodes", "many"], "Invalid value for '--episodes'"),
])
def test_bad_input_one_line(args, needle, capsys, tmp_path):
    code = main(["train", "-n", "5", *args])
    err = capsys.readouterr().err
    assert code != 0
    assert needle in one_line_error(err)


def test_version_is_the_installed_one(capsys):
    from importlib.metadata import version

    import frozenlab

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"frozenlab {version('frozenlab')}\n"
    assert frozenlab.__version__ == version("frozenlab")
    assert "annotations" not in dir(frozenlab)  # no __future__ name among the package's


def test_rewards_as_text_are_read_once_for_train_and_the_command_line():
    from frozenlab.model import resolve_rewards

    assert resolve_rewards("10,-5,-0.1") == (10.0, -5.0, -0.1)
    for bad in ("10,-5", "10,x,0", "1,nan,0", "1,2,3,4"):
        with pytest.raises(ValueError, match=r"^rewards: expected 'original', 'reshaped' or "
                                             r"three finite numbers GOAL,HOLE,STEP, got "):
            resolve_rewards(bad)
    text = train("q_learning", "4x4", episodes=30, seed=1, rewards="10,-5,-0.1")
    triple = train("q_learning", "4x4", episodes=30, seed=1, rewards=(10, -5, -0.1))
    assert text.config == triple.config and text.q.tobytes() == triple.q.tobytes()


@pytest.mark.parametrize("map_name,episodes", [("4x4", 3000), ("10x10", 20_000)])
def test_default_episodes_depend_on_the_lake(map_name, episodes, capsys):
    assert main(["train", "-a", "q-learning", "-m", map_name, "--json"]) == 0
    out = capsys.readouterr()
    summary = json.loads(out.out)
    assert summary["episodes"] == episodes and summary["found_correct"]
    assert out.err == ""  # the policy reaches the goal: no note
    direct = train("q_learning", map_name, episodes=episodes, seed=0,
                   **train_defaults("q_learning", episodes)).summary()
    assert summary["ratio_reaching"] == direct["ratio_reaching"]


def test_help_states_the_default_episodes(capsys):
    assert main(["train", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "default: 3000 on a lake of at most 16 cells" in text and "20000" in text


@pytest.mark.parametrize("as_json", [False, True])
def test_a_policy_that_misses_the_goal_gets_a_note(as_json, capsys):
    args = ["train", "-a", "sarsa", "-n", "3", "--seed", "1", "--alpha", "0.1"]
    # the same run through the API: its greedy policy does not reach the goal
    direct = train("sarsa", "4x4", episodes=3, seed=1, alpha=0.1,
                   q_init=train_defaults("sarsa", 3)["q_init"]).summary()
    assert direct["success_probability"] == 0 and direct["final_path_length"] is None
    assert main(args + (["--json"] if as_json else [])) == 0
    out = capsys.readouterr()
    lines = out.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("frozenlab: note: the final greedy policy "
                                                   "does not reach the goal after 3 episodes")
    assert "--episodes 6" in lines[0] and "leave out --gamma, --alpha" in lines[0]
    if as_json:
        assert json.loads(out.out)["success_probability"] == 0  # stdout: JSON only
    else:
        assert "ratio of reaching" in out.out


def test_the_note_without_own_settings_points_to_the_shown_length(capsys):
    assert main(["train", "-a", "double-q", "-m", "10x10", "-n", "20", "--json"]) == 0
    err = capsys.readouterr().err
    assert "train longer (--episodes 20,000)" in err
    assert "every seed of the evidence at 20,000 episodes" in err


def test_monte_carlo_on_10x10_says_what_the_evidence_found(capsys):
    assert main(["train", "-a", "mc", "-m", "10x10", "-n", "200", "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["found_correct"] is False
    assert "Monte Carlo on the 10x10 lake found a correct policy in no seed" in out.err
    assert "try a TD learner (-a q-learning)" in out.err and len(out.err.splitlines()) == 1
