"""LakeMap: parsing, built-ins, random maps, errors; property-based with hypothesis."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frozenlab import LakeMap, MapError, TabularModel
from frozenlab.maps import BUILTIN_10X10_SEED


def test_builtin_4x4_is_the_reports_figure_1():
    lake = LakeMap.builtin("4x4")
    assert lake.rows == ("SFFF", "FHFH", "FFFH", "HFFG")
    assert lake.shape == (4, 4) and lake.n_holes == 4 and lake.shortest_path_length() == 6


def test_builtin_10x10_is_documented_and_regenerates():
    lake = LakeMap.builtin("10x10")
    assert lake.shape == (10, 10) and lake.n_holes == 25
    assert lake.start == (0, 0) and lake.goal == (9, 9)
    assert lake.shortest_path_length() == 18
    assert LakeMap.random(10, 0.25, seed=BUILTIN_10X10_SEED) == lake


def test_parse_forms_agree(tmp_path):
    rows = ["SFF", "FHF", "FFG"]
    f = tmp_path / "lake.txt"
    f.write_text("\n".join(rows) + "\n\n")
    a, b, c = LakeMap.parse(rows), LakeMap.parse("\n".join(rows)), LakeMap.load(f)
    assert a == b == c and hash(a) == hash(c) and str(a) == "SFF\nFHF\nFFG"
    assert LakeMap.resolve(str(f)) == a and LakeMap.resolve(a) is a


@pytest.mark.parametrize("rows,needle", [
    ([], "empty"),
    (["SFF", "FG"], "row 1: has 2 columns"),
    (["SXF", "FFG"], "row 0, column 1: unknown tile 'X'"),
    (["FFF", "FFG"], "no S"),
    (["SFS", "FFG"], "2 S (start) tiles"),
    (["SFF", "FFF"], "no G"),
    (["SFG", "GFF"], "2 G (goal) tiles"),
    (["SHF", "HFG"], "goal at row 1, column 2 is unreachable"),
    (["SG"], "1x2"),
])
def test_bad_maps_name_the_problem(rows, needle):
    with pytest.raises(MapError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        LakeMap.parse(rows)


@pytest.mark.parametrize("kwargs,needle", [
    ({"size": 1}, "at least 2"),
    ({"size": (3, 1)}, "at least 2"),
    ({"size": "big"}, "expected an int"),
    ({"size": 4, "hole_fraction": 1.0}, r"\[0, 1\)"),
    ({"size": 4, "hole_fraction": -0.1}, r"\[0, 1\)"),
    ({"size": 3, "hole_fraction": 0.9}, "leave room for a path"),
])
def test_bad_random_arguments(kwargs, needle):
    with pytest.raises(MapError, match=needle):
        LakeMap.random(**kwargs)


def test_unknown_names_and_files():
    with pytest.raises(MapError, match="not a built-in map"):
        LakeMap.resolve("8x8x8")
    with pytest.raises(MapError, match="no such file"):
        LakeMap.load("/nonexistent/lake.txt")


@settings(max_examples=60, deadline=None)
@given(rows=st.integers(2, 12), cols=st.integers(2, 12), frac=st.floats(0, 0.4),
       seed=st.integers(0, 2**32 - 1))
def test_random_maps_have_a_path_and_parse_back(rows, cols, frac, seed):
    try:
        lake = LakeMap.random((rows, cols), frac, seed=seed)
    except MapError as exc:  # only when the requested holes cannot leave a path
        assert "leave room" in str(exc) or "no map with a path" in str(exc)
        return
    assert lake.n_holes == round(frac * rows * cols)
    assert lake.grid[0, 0] == "S" and lake.grid[-1, -1] == "G"
    assert LakeMap.parse(str(lake)) == lake
    assert lake.shortest_path_length() >= rows + cols - 2
    assert LakeMap.random((rows, cols), frac, seed=seed) == lake  # reproducible
    model = TabularModel.from_lake(lake, slip=0.3)
    np.testing.assert_allclose(model.prob.sum(axis=2), 1.0)
    assert model.next_state.min() >= 0 and model.next_state.max() < rows * cols


@settings(max_examples=60, deadline=None)
@given(rows=st.lists(st.text(alphabet="SFHGX .", min_size=0, max_size=6), max_size=5))
def test_arbitrary_text_parses_or_raises_map_error(rows):
    try:
        lake = LakeMap.parse(rows)
    except MapError as exc:
        assert str(exc)  # a message, never an empty one
    else:
        assert lake.shortest_path_length() >= 1


def test_large_rectangular_lake_generates_fast():
    lake = LakeMap.random((200, 150), 0.25, seed=1)
    assert lake.shape == (200, 150) and lake.n_holes == round(0.25 * 200 * 150)
    assert lake.shortest_path_length() >= 348


def test_builtin_8x8_is_gymnasiums():
    from gymnasium.envs.toy_text.frozen_lake import MAPS

    lake = LakeMap.builtin("8x8")
    assert list(lake.rows) == list(MAPS["8x8"]) and LakeMap.resolve("8x8") == lake
    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=False)
    desc = ["".join(c.decode() for c in row) for row in env.unwrapped.desc]
    assert list(lake.rows) == desc


def test_random_lakes_like_the_reports():
    """Conditioned like the report's 10x10 lake: 25 holes, start and goal in the corners, a
    shortest path of 18 moves, start and goal each with two open neighbours."""
    lakes = [LakeMap.random(10, 0.25, seed=s, shortest=18, open_corners=True) for s in range(6)]
    assert len(set(lakes)) == 6
    for lake in lakes:
        grid = lake.grid
        assert lake.n_holes == 25 and lake.start == (0, 0) and lake.goal == (9, 9)
        assert lake.shortest_path_length() == 18
        assert grid[0, 1] != "H" and grid[1, 0] != "H"
        assert grid[9, 8] != "H" and grid[8, 9] != "H"
    # the built-in lake is one of them: it meets the conditions of its own recipe
    builtin = LakeMap.builtin("10x10")
    assert builtin.shortest_path_length() == 18
    assert builtin.grid[0, 1] != "H" and builtin.grid[1, 0] != "H"
    # without conditions the draws are those of before (the built-in map's seed gives it)
    assert LakeMap.random(10, 0.25, seed=BUILTIN_10X10_SEED) == builtin
    with pytest.raises(MapError, match="of 2 moves found in 50 draws"):
        LakeMap.random(3, 0.2, seed=0, shortest=2, max_tries=50)
    with pytest.raises(MapError, match="shortest: expected a number of moves >= 1"):
        LakeMap.random(10, 0.25, seed=0, shortest=0)
