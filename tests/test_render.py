"""Pictures: frames, text, GIFs, PNGs, path figures and the tkinter window (policy paths
themselves: test_rollout.py)."""

from __future__ import annotations

import os
import time

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image

from frozenlab import FrozenLakeEnv, LakeMap, TabularModel
from frozenlab import render as R
from frozenlab.rollout import path_figure, record_policy
from frozenlab.window import LakeWindow

LAKE4 = LakeMap.builtin("4x4")
#: A greedy policy on 4x4 with the shortest path 0 → 4 → 8 → 9 → 13 → 14 → 15.
SHORTEST = np.array([1, 2, 1, 0, 1, 0, 1, 0, 2, 1, 1, 0, 0, 2, 2, 0])
SHORTEST_PATH = [0, 4, 8, 9, 13, 14, 15]


def _centre(img, r, c, cell):
    return tuple(int(v) for v in img[r * cell + cell // 2, c * cell + cell // 2])


# ---------------------------------------------------------------------------- frames
@pytest.mark.parametrize("cell", [8, 13, 64])
@pytest.mark.parametrize("name", ["4x4", "10x10"])
def test_frame_shape_and_colours(name, cell):
    lake = LakeMap.builtin(name)
    img = R.lake_frame(lake, cell=cell)
    assert img.shape == (lake.nrows * cell, lake.ncols * cell, 3) and img.dtype == np.uint8
    grid = lake.grid
    for r in range(lake.nrows):
        for c in range(lake.ncols):
            expected = {"H": R.HOLE, "F": R.ICE, "S": R.ROBOT, "G": R.FRISBEE}[grid[r, c]]
            assert _centre(img, r, c, cell) == expected, (r, c)
    # Grid lines: the top-left pixel of an ice cell is grey; an ice cell's inside is white.
    assert tuple(img[0, cell]) == R.GRID
    assert tuple(img[cell // 4, cell + cell // 4]) == R.ICE


def test_robot_positions_and_hiding():
    cell = 16
    by_state = R.lake_frame(LAKE4, robot=6, cell=cell)
    by_cell = R.lake_frame(LAKE4, robot=(1, 2), cell=cell)
    np.testing.assert_array_equal(by_state, by_cell)
    assert _centre(by_state, 1, 2, cell) == R.ROBOT
    assert _centre(by_state, 0, 0, cell) == R.ICE  # the start tile is ice without the robot
    hidden = R.lake_frame(LAKE4, robot=False, cell=cell)
    assert _centre(hidden, 0, 0, cell) == R.ICE
    on_goal = R.lake_frame(LAKE4, robot=15, cell=64)
    # Red disc inside a green ring on the goal.
    assert _centre(on_goal, 3, 3, 64) == R.ROBOT
    assert tuple(on_goal[3 * 64 + 32, 3 * 64 + 32 + 21]) == R.FRISBEE


def test_circles_are_anti_aliased():
    img = R.lake_frame(LAKE4, robot=False, cell=64)
    patch = img[3 * 64 : 4 * 64, 3 * 64 : 4 * 64].reshape(-1, 3)
    colours = {tuple(p) for p in patch}
    blends = colours - {R.ICE, R.FRISBEE, R.GRID}
    assert len(blends) >= 5  # edge pixels blend green into white
    # The disc is round: its area is pi r^2 within 2 %.
    green = np.all(patch == R.FRISBEE, axis=1).sum() + 0.5 * len(
        [p for p in patch if tuple(p) in blends])
    assert green == pytest.approx(np.pi * (R.FRISBEE_RADIUS * 64) ** 2, rel=0.02)


def test_path_arrows_are_red_and_follow_the_path():
    cell = 48
    plain = R.lake_frame(LAKE4, robot=False, cell=cell)
    img = R.lake_frame(LAKE4, robot=False, cell=cell, path=SHORTEST_PATH)
    changed = np.any(img != plain, axis=2)
    # Arrows join the centres of (0,0)→(1,0): the pixel half-way between them is red.
    y, x = cell, cell // 2
    assert img[y, x][0] > 180 and img[y, x][1] < 60
    # Nothing drawn on a cell off the path, e.g. (0, 3).
    assert not changed[0:cell, 3 * cell : 4 * cell].any()
    # Arrow heads are anti-aliased too (intermediate shades of red).
    reds = {tuple(p) for p in img[changed]}
    assert len(reds) > 10


def test_check_cell_is_public():
    assert R.check_cell(np.int64(16)) == 16
    for bad in (7, 513, 16.0, True, "16"):
        with pytest.raises(ValueError, match=r"^cell: expected an integer pixel size 8\.\.512"):
            R.check_cell(bad)


def test_frame_errors():
    with pytest.raises(ValueError, match="cell"):
        R.lake_frame(LAKE4, cell=4)
    with pytest.raises(ValueError, match="state 16 is outside"):
        R.lake_frame(LAKE4, robot=16)
    with pytest.raises(ValueError, match="row 4, column 0"):
        R.lake_frame(LAKE4, robot=(4, 0))
    with pytest.raises(ValueError, match="path: state 99"):
        R.lake_frame(LAKE4, path=[0, 99])
    with pytest.raises(ValueError, match="not a built-in map"):
        R.lake_frame("3x3")
    with pytest.raises(ValueError, match="^lake: expected a map name"):
        R.lake_frame(5)
    taxi = TabularModel.from_gymnasium(gym.make("Taxi-v4"))
    with pytest.raises(ValueError, match="^lake: Taxi-v4 has no lake map to draw"):
        R.lake_frame(taxi)


def test_frame_of_a_gymnasium_frozenlake():
    env = gym.make("FrozenLake-v1")
    np.testing.assert_array_equal(R.lake_frame(env, cell=8), R.lake_frame("4x4", cell=8))


def test_env_rgb_array_matches_lake_frame():
    env = gym.make("frozenlab/FrozenLake10x10-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(2)
    np.testing.assert_array_equal(env.render(), R.lake_frame("10x10", robot=1, cell=64))


# ---------------------------------------------------------------------------- text
def test_text_like_gymnasium_ansi():
    env = FrozenLakeEnv(render_mode="ansi")
    env.reset(seed=0)
    assert env.render() == "\n\x1b[41mS\x1b[0mFFF\nFHFH\nFFFH\nHFFG\n"
    env.step(1)
    assert env.render() == "  (Down)\nSFFF\n\x1b[41mF\x1b[0mHFH\nFFFH\nHFFG\n"


def test_text_plain_and_path():
    assert R.lake_text(LAKE4, robot=5, color=False) == "\nSFFF\nF@FH\nFFFH\nHFFG\n"
    assert R.lake_text(LAKE4, robot=False, path=SHORTEST_PATH) == "\n↓FFF\n↓HFH\n→↓FH\nH→→G\n"


# ---------------------------------------------------------------------------- files
def test_save_png_is_atomic(tmp_path):
    out = tmp_path / "lake.png"
    img = R.lake_frame(LAKE4, cell=16)
    R.save_png(img, out)
    np.testing.assert_array_equal(np.asarray(Image.open(out).convert("RGB")), img)
    before = out.read_bytes()
    with pytest.raises(TypeError):
        R.save_png(np.zeros((4, 4, 3), dtype=object), out)
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lake.png"]  # no temp file left
    with pytest.raises(OSError, match="does not exist"):
        R.save_png(img, tmp_path / "missing" / "lake.png")
    # The file gets the mode of an ordinary new file, not the temporary file's 0600.
    umask = os.umask(0o022)
    try:
        R.save_png(img, tmp_path / "new.png")
    finally:
        os.umask(umask)
    assert (tmp_path / "new.png").stat().st_mode & 0o777 == 0o644


def test_save_gif_from_frames(tmp_path):
    frames = record_policy(TabularModel.from_lake("4x4"), SHORTEST, cell=16)
    out = R.save_gif(frames, tmp_path / "run.gif", fps=5)
    with Image.open(out) as gif:
        assert gif.n_frames == len(SHORTEST_PATH)
        assert gif.info["duration"] == 200 and gif.info["loop"] == 0
        gif.seek(3)
        np.testing.assert_array_equal(np.asarray(gif.convert("RGB")), frames[3])
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]


def test_save_gif_from_envs(tmp_path):
    collected = gym.make("frozenlab/FrozenLake-v0", render_mode="rgb_array_list")
    collected.reset(seed=0)
    for a in (1, 1, 2):
        collected.step(a)
    R.save_gif(collected, tmp_path / "a.gif")
    env = FrozenLakeEnv(cell=16)  # any render mode: drawn from its trajectory
    env.reset(seed=0)
    for a in (1, 1, 2):
        env.step(a)
    R.save_gif(env, tmp_path / "b.gif")
    for name, cell in (("a.gif", 64), ("b.gif", 16)):
        with Image.open(tmp_path / name) as gif:
            assert gif.n_frames == 4 and gif.size == (4 * cell, 4 * cell)


def test_save_gif_errors(tmp_path):
    with pytest.raises(ValueError, match="no frames"):
        R.save_gif([], tmp_path / "x.gif")
    with pytest.raises(ValueError, match="frame 1 has shape"):
        R.save_gif([np.zeros((4, 4, 3), np.uint8), np.zeros((5, 4, 3), np.uint8)],
                   tmp_path / "x.gif")
    with pytest.raises(ValueError, match="fps"):
        R.save_gif([np.zeros((4, 4, 3), np.uint8)], tmp_path / "x.gif", fps=0)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------- policies
def test_record_policy_on_a_slippery_lake_is_seeded(tmp_path):
    model = TabularModel.from_lake("4x4", slip=2 / 3)
    a = record_policy(model, SHORTEST, cell=8, seed=1)
    b = record_policy(model, SHORTEST, cell=8, seed=1, path=tmp_path / "s.gif")
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert (tmp_path / "s.gif").is_file()


def test_path_figure(tmp_path):
    fig = path_figure(LAKE4, SHORTEST, title="Q-learning, 4x4")
    ax = fig.axes[0]
    assert ax.get_title() == "Q-learning, 4x4"
    assert list(ax.get_xticks()) == [] and list(ax.get_yticks()) == []
    shown = ax.images[0].get_array()
    np.testing.assert_array_equal(shown, R.lake_frame(LAKE4, cell=64, path=SHORTEST_PATH))
    fig.savefig(tmp_path / "fig.png")


# ---------------------------------------------------------------------------- window
def _robot_centre(window):
    x0, y0, x1, y1 = window.canvas.coords(window.canvas.find_withtag("robot")[0])
    return (x0 + x1) / 2, (y0 + y1) / 2


@pytest.mark.display
def test_window_draws_the_lake(display):
    lake = LakeMap.builtin("10x10")
    with LakeWindow(lake, cell=20) as window:
        canvas = window.canvas
        assert len(canvas.find_withtag("hole")) == lake.n_holes == 25
        assert len(canvas.find_withtag("ice")) == 100 - 25
        assert len(canvas.find_withtag("frisbee")) == 1
        assert int(canvas.cget("width")) == 200
        assert _robot_centre(window) == (10, 10)
        window.show(12)
        assert window.robot_cell() == (1, 2) and _robot_centre(window) == (50, 30)
        window.show((9, 9), title="at the goal")
        assert window.root.title() == "at the goal"
    assert not window.is_open
    window.close()  # twice is fine


@pytest.mark.display
def test_human_mode_moves_the_robot(display):
    env = gym.make("frozenlab/FrozenLake-v0", render_mode="human")
    env.reset(seed=0)
    window = env.unwrapped._window
    assert window is not None and window.robot_cell() == (0, 0)
    start = time.monotonic()
    env.step(1)
    assert window.robot_cell() == (1, 0)
    # Paced at render_fps: a new frame waits for 1/4 s after the previous one.
    assert time.monotonic() - start >= 0.2
    assert "step 1 (down)" in window.root.title()
    env.close()
    assert not window.is_open and env.unwrapped._window is None
