"""frozenlab train: the table, --json, --save; bad input gives one line and a non-zero exit."""

from __future__ import annotations

import json

import pytest

from frozenlab import train
from frozenlab.cli import main
from frozenlab.training import TrainingResult
from helpers import assert_same_bits, one_line_error


def test_train_json_matches_the_api(capsys):
    assert main(["train", "-a", "sarsa", "--map", "4x4", "-n", "400", "--seed", "3", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    direct = train("sarsa", "4x4", episodes=400, seed=3).summary()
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
                   actions="valid")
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
