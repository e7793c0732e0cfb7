"""``frozenlab show`` and ``frozenlab play``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from frozenlab import render, rollout
from frozenlab.cli import main
from frozenlab.window import LakeWindow
from helpers import one_line_error

FROZENLAB = Path(sys.executable).with_name("frozenlab")


def test_show_prints_the_lake(capsys):
    assert main(["show", "--map", "10x10"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "SFFFFHFFHH" and out[9] == "FFFHFFFFFG"
    assert out[10] == "lake 10x10: 25 holes, shortest path 18 moves"
    assert out[11] == "rewards: goal +1, hole -1, step +0"


def test_show_json_and_picture(tmp_path, capsys):
    out = tmp_path / "lake.png"
    assert main(["show", "--map", "4x4", "--rewards", "reshaped", "--out", str(out), "--cell",
                 "20", "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts == {"map": "4x4", "rows": ["SFFF", "FHFH", "FFFH", "HFFG"], "shape": [4, 4],
                     "holes": 4, "shortest_path": 6, "rewards": [10.0, -1.0, -0.01],
                     "out": str(out)}
    picture = np.asarray(Image.open(out).convert("RGB"))
    np.testing.assert_array_equal(picture, render.lake_frame("4x4", cell=20))


def test_show_a_map_file(tmp_path, capsys):
    f = tmp_path / "lake.txt"
    f.write_text("SFH\nFFG\n")
    assert main(["show", "--map", str(f), "--rewards", "2,-3,-0.5"]) == 0
    out = capsys.readouterr().out
    assert "lake 2x3: 1 holes, shortest path 3 moves" in out
    assert "rewards: goal +2, hole -3, step -0.5" in out


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--map", "5x5"], "map '5x5': not a built-in map"),
        (["--map", "{dir}"], "cannot read it"),
        (["--map", "{bad}"], "unknown tile"),
        (["--cell", "4"], "--cell 4: expected a pixel size from 8 to 512"),
        (["--cell", "1000"], "--cell 1000"),
        (["--out", "{dir}/missing/lake.png"], "does not exist"),
        (["--out", "{dir}/lake.jpg"], "ending in .png"),
        (["--out", "{dir}"], "ending in .png"),
        (["--rewards", "big"], "--rewards 'big'"),
        (["--rewards", "1,2"], "--rewards '1,2'"),
        (["--rewards", "1,inf,0"], "--rewards '1,inf,0'"),
        (["--gif", "{dir}/a.gif"], "--gif: needs --policy"),
        (["--policy", "{dir}/none.npz"], "--policy"),
        (["--policy", "{bad}"], "--policy"),
    ],
)
def test_show_bad_input_is_one_line_and_writes_nothing(args, fragment, tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("SFX\nFFG\n")
    args = [a.format(dir=tmp_path, bad=bad) for a in args]
    before = sorted(tmp_path.iterdir())
    assert main(["show", *args, "--out", str(tmp_path / "lake.png")] if "--out" not in args
                else ["show", *args]) != 0
    assert fragment in one_line_error(capsys.readouterr().err)
    assert sorted(tmp_path.iterdir()) == before


def test_show_unwritable_out(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if _can_write(locked):
            pytest.skip("this user can write to a read-only directory (root)")
        assert main(["show", "--out", str(locked / "lake.png")]) == 1
        assert "not writable" in one_line_error(capsys.readouterr().err)
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o700)


def _can_write(directory: Path) -> bool:
    try:
        (directory / ".probe").write_text("")
    except OSError:
        return False
    (directory / ".probe").unlink()
    return True


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    training = pytest.importorskip("frozenlab.training")
    result = training.train("q_learning", "4x4", episodes=1500, seed=0)
    path = tmp_path_factory.mktemp("run") / "q4.npz"
    result.save(path)
    return path, result


def test_show_policy_draws_the_greedy_path(run_file, tmp_path, capsys):
    path, result = run_file
    gif = tmp_path / "q4.gif"
    assert main(["show", "--policy", str(path), "--gif", str(gif), "--cell", "16"]) == 0
    out = capsys.readouterr().out
    states = rollout.policy_path(result.model, result.greedy_policy())
    assert f"greedy path: {len(states) - 1} moves to the goal" in out
    png = path.with_name("q4_path.png")  # the default: beside the policy file
    assert f"wrote {png}" in out and f"wrote {gif}" in out
    np.testing.assert_array_equal(np.asarray(Image.open(png).convert("RGB")),
                                  render.lake_frame(result.lake, cell=16, path=states))
    with Image.open(gif) as g:
        assert g.n_frames == len(states)


def test_show_policy_on_a_slippery_lake_gives_the_exact_success(tmp_path, capsys):
    """On a slippery lake the drawn path is that of the intended moves, which may loop where
    the slips carry the robot on (review of issue 19: "does not reach the goal" for a policy
    that reaches it with probability 0.9992): show says so and prints the exact success
    probability, the one the run's summary has."""
    training = pytest.importorskip("frozenlab.training")
    result = training.train("sarsa", "8x8", episodes=4000, seed=3, slip=0.2)
    path = result.save(tmp_path / "s8.npz")
    assert main(["show", "--policy", str(path), "--out", str(tmp_path / "s8.png"),
                 "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    summary = result.summary()
    assert facts["slip"] == 0.2 and facts["greedy_path"]["intended_moves_only"] is True
    assert facts["success_probability"] == pytest.approx(summary["success_probability"],
                                                         abs=1e-12)
    assert main(["show", "--policy", str(path), "--out", str(tmp_path / "s8.png")]) == 0
    out = capsys.readouterr().out
    assert "greedy path of the intended moves (the lake slips with probability 0.2)" in out
    assert (f"the policy reaches the goal with probability "
            f"{summary['success_probability']:.4g} (exact, with the slips)") in out


def test_show_policy_json_and_map_mismatch(run_file, tmp_path, capsys):
    path, _ = run_file
    out = tmp_path / "p.png"
    assert main(["show", "--policy", str(path), "--out", str(out), "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["greedy_path"]["reaches_goal"] is True and facts["out"] == str(out)
    assert main(["show", "--policy", str(path), "--map", "10x10", "--out", str(out)]) == 1
    assert "differs from the lake" in one_line_error(capsys.readouterr().err)


def test_real_script(tmp_path):
    out = tmp_path / "lake.png"
    proc = subprocess.run([str(FROZENLAB), "show", "--map", "4x4", "--out", str(out)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("SFFF\nFHFH\nFFFH\nHFFG\n")
    assert out.is_file()
    proc = subprocess.run([str(FROZENLAB), "show", "--map", "nope"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "map 'nope'" in proc.stderr


# ---------------------------------------------------------------------------- play
def test_play_bad_input(capsys):
    assert main(["play", "--map", "nope"]) == 1
    assert "map 'nope'" in one_line_error(capsys.readouterr().err)
    assert main(["play", "--slip", "2"]) == 1
    assert "--slip 2.0" in one_line_error(capsys.readouterr().err)
    assert main(["play", "--actions", "some"]) == 1
    assert "--actions 'some'" in one_line_error(capsys.readouterr().err)


def test_play_without_a_display(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["play"]) == 1
    assert "cannot open a window" in one_line_error(capsys.readouterr().err)


@pytest.mark.display
def test_play_session_moves_with_keys(display):
    from frozenlab import FrozenLakeEnv
    from frozenlab.cli.lake import PlaySession

    env = FrozenLakeEnv(actions="valid")
    window = LakeWindow(env.lake, cell=16)
    try:
        game = PlaySession(env, window)
        assert game.press("Left")  # not valid at the start: the robot stays
        assert window.robot_cell() == (0, 0) and "not a valid move" in window.root.title()
        game.press("Down")
        assert window.robot_cell() == (1, 0) and "down: reward +0" in window.root.title()
        game.press("Right")  # into the hole at (1, 1)
        assert window.robot_cell() == (1, 1) and "fell into a hole" in window.root.title()
        game.press("Down")
        assert "episode over (hole)" in window.root.title()
        game.press("r")
        assert window.robot_cell() == (0, 0) and env.steps == 0
        assert game.press("q") is False and not window.is_open
    finally:
        window.close()


@pytest.mark.display
def test_play_command_runs_the_window(display, monkeypatch):
    """The command builds the window and binds the keys; mainloop is replaced by key presses."""
    seen = {}

    def fake_mainloop(self):
        handler = self.root.bind("<Key>")
        assert handler  # a Tcl command string: the key binding exists
        seen["title"] = self.root.title()
        self.root.focus_force()  # Tk delivers key events to the window with the focus
        self.update()
        for key in ("Down", "Down", "Right"):
            self.root.event_generate("<Key>", keysym=key, when="now")
        self.update()
        seen["robot"] = self.robot_cell()

    monkeypatch.setattr(LakeWindow, "mainloop", fake_mainloop)
    assert main(["play", "--map", "4x4", "--cell", "16"]) == 0
    assert "arrow keys move" in seen["title"]
    assert seen["robot"] == (2, 1)
