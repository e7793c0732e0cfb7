"""What the README states about the package's constants is what the package holds."""

from __future__ import annotations

from pathlib import Path

from frozenlab.model import REWARD_SCHEMES

README = Path(__file__).parents[1] / "README.md"


def test_the_readme_states_the_rewards_of_the_environments():
    text = " ".join(README.read_text(encoding="utf-8").split())
    goal, hole, step = REWARD_SCHEMES["original"]
    assert f"the original reward (+{goal:g} at the frisbee, {hole:g} in a hole, {step:g} a step)" \
        in text
    goal, hole, step = REWARD_SCHEMES["reshaped"]
    assert f"a reshaped reward (+{goal:g}, {hole:g}, {step:g} a step)" in text


def test_the_train_and_show_commands_run_as_shown_in_a_folder_of_ones_own(tmp_path, capsys,
                                                                          monkeypatch):
    """Issue 19 (found 7): the README's `frozenlab show --policy q10.npz --out docs/...` failed
    outside the repository. The commands of its train block run as they are in an empty
    folder, and the table under them holds what the run's --json summary says."""
    import json
    import re
    import shlex

    from frozenlab.cli import main

    text = README.read_text(encoding="utf-8")
    block = text.split("<!-- BEGIN train-table -->", 1)[1].split("<!-- END train-table -->")[0]
    commands = [shlex.split(line[2:]) for line in block.splitlines() if line.startswith("$ ")]
    assert [c[:2] for c in commands] == [["frozenlab", "train"], ["frozenlab", "show"]]
    monkeypatch.chdir(tmp_path)
    for command in commands:
        assert main(command[1:]) == 0, capsys.readouterr().err
    for name in ("q10.npz", "q-learning-10x10-path.png", "q-learning-10x10.gif"):
        assert (tmp_path / name).is_file(), name
    capsys.readouterr()
    assert main([*commands[0][1:], "--save", "again.npz", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    shown = dict(re.findall(r"^\| ([^|]+?) \| ([^|]+?) \|$", block, re.MULTILINE))
    assert shown["ratio of reaching"] == f"{summary['ratio_reaching']:.4f}"
    assert shown["episodes to correct policy"] == f"{summary['episodes_to_correct']:,}"
