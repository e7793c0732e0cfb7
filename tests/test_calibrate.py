"""``frozenlab calibrate``: on a small real grid study, each setting's score against a hand
computation with ``metrics.runs_score`` and the smallest chosen; on constructed grids, falling
against falling + cut, the sum over environments, never scored by the share that found one,
incompatible settings never chosen; the within-interval flags against a numpy bootstrap; bad
targets and bad study directories refused with one line; the ``--json`` schema."""

from __future__ import annotations

import json
import math
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from frozenlab.calibrate import (
    COLUMNS,
    FIT_COLUMNS,
    Target,
    TargetError,
    aggregate_row,
    build_grids,
    calibrate,
    inside,
    parse_target,
    shipped_target,
)
from frozenlab.calibration_protocol import CAP_LIMIT
from frozenlab.cli import main
from frozenlab.metrics import runs_score
from frozenlab.study.store import load_results
from helpers import finished_study, frozenlab_cmd, one_line_error
from independent import numpy_interval

ALGORITHMS = ("mc", "sarsa", "q_learning")
ENVIRONMENTS = ("original", "reshaped", "valid")
STUDY = """\
    seeds = 3
    algorithms = ["mc", "sarsa", "q_learning"]
    lakes = ["4x4"]
    episodes = 300
    [environments]
    original = {}
    reshaped = { rewards = "reshaped" }
    valid = { actions = "valid" }
    [hyperparameters.default]
    epsilon = ["0.05", "0.3", "linear:1:0.01:150"]
    alpha = 0.3
"""


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    """A finished grid study: 4x4 × 3 environments × 3 algorithms × 3 settings × 3 seeds."""
    return finished_study(tmp_path_factory.mktemp("calibrate"), STUDY)


@pytest.fixture(scope="module")
def results(grid):
    return load_results(grid)


def own_row(seeds: pd.DataFrame) -> list:
    """A target row from a setting's own seeds, computed here: the median over seeds of each
    number (never ranked above every number, so a median that is never gives null)."""
    row: list = []
    falling = seeds["ratio_falling"].to_numpy(float) + seeds["ratio_cut"].to_numpy(float)
    for x in (seeds["ratio_reaching"].to_numpy(float), falling,
              seeds["episodes_to_plateau"].to_numpy(float),
              seeds["final_path_length"].to_numpy(float)):
        med = float(np.median(np.where(np.isnan(x), np.inf, x)))
        row.append(None if math.isinf(med) else med)
    return row


def own_target(results: pd.DataFrame, setting: str) -> dict:
    tables: dict = {}
    for (alg, lake, env), seeds in results[results["setting"] == setting].groupby(
            ["algorithm", "lake", "environment"], sort=False):
        tables.setdefault(alg, {}).setdefault(lake, {})[env] = own_row(seeds)
    return {"source": f"setting {setting} of the test grid", "tables": tables}


def by_hand_score(results: pd.DataFrame, target: Target, alg: str, setting: str) -> float:
    """A setting's score computed from the results with metrics.runs_score, one number at a
    time: reaching, episode number (episodes_to_plateau) and episode length per environment."""
    total = 0.0
    rows = results[(results["algorithm"] == alg) & (results["setting"] == setting)]
    for env, goal in target.tables[alg]["4x4"].items():
        seeds = rows[rows["environment"] == env]
        for key in ("ratio_reaching", "episodes_to_plateau", "final_path_length"):
            total += runs_score(goal[key], seeds[key].to_numpy(float))
    return total


def run_cli(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


# --------------------------------------------------------------------------- the choice
def test_the_grid_has_three_settings_per_algorithm(results):
    assert set(results["algorithm"]) == set(ALGORITHMS)
    assert set(results["environment"]) == set(ENVIRONMENTS)
    for alg in ALGORITHMS:
        assert results[results["algorithm"] == alg]["setting"].nunique() == 3
    for key in ("ratio_reaching", "ratio_falling", "ratio_cut", "episodes_to_plateau",
                "final_path_length", "found_correct"):
        assert key in results.columns


def test_the_score_is_the_sum_of_runs_scores_and_the_smallest_wins(results):
    settings = list(dict.fromkeys(results["setting"]))
    for setting in settings:
        target = parse_target(own_target(results, setting), "own")
        cal = calibrate(results, target)
        assert [(c.lake, c.algorithm) for c in cal.choices] == [("4x4", a) for a in ALGORITHMS]
        for choice in cal.choices:
            by_hand = {s: by_hand_score(results, target, choice.algorithm, s) for s in settings}
            assert dict(choice.ranking) == pytest.approx(by_hand)
            best = min(by_hand.values())
            # the smallest score wins, ties to the first in grid order
            assert choice.setting == next(s for s in settings if by_hand[s] == best)
            assert choice.score == pytest.approx(best)
            # a target at the setting's own medians scores at most its ties' share
            assert by_hand[setting] <= 9 * 2 / 3 + 1e-9
            assert [c["environment"] for c in choice.cells] == list(ENVIRONMENTS)


def test_the_command_prints_the_choice_and_its_checks(grid, results, tmp_path, capsys):
    setting = list(dict.fromkeys(results["setting"]))[1]
    path = tmp_path / "target.json"
    path.write_text(json.dumps(own_target(results, setting)))
    code, out, err = run_cli(["calibrate", grid, "--target", path, "--json"], capsys)
    assert code == 0, err
    data = json.loads(out)
    target = parse_target(own_target(results, setting), "own")
    for c in data["choices"]:
        assert c["score"] == pytest.approx(by_hand_score(results, target, c["algorithm"],
                                                         c["setting"]))
    code, out, err = run_cli(["calibrate", grid, "--target", path], capsys)
    assert code == 0, err
    assert "score: sum over the environments" in out
    assert "chosen in" in out and "of seed resamples" in out
    assert "left out: fit on the others scores" in out


def test_the_default_target_is_the_reports_tables(grid, capsys):
    code, out, err = run_cli(["calibrate", grid], capsys)
    assert code == 0, err
    assert out.startswith("target: frozenlab/data/report_tables.json (the ME5406")
    for alg in ALGORITHMS:  # the report's 10x10 tables are skipped: the study has no 10x10
        assert f"skipped: {alg} on 10x10 (lake not in the study)" in out
    assert "of 36 target numbers within the middle 95% of the chosen settings' single runs" \
        in out
    assert shipped_target().tables["mc"]["4x4"]["original"] == {
        "ratio_reaching": 0.856, "ratio_falling": 0.144, "episodes_to_plateau": 1500.0,
        "final_path_length": 6.0}


def test_json_schema(grid, capsys):
    code, out, err = run_cli(["calibrate", grid, "--json"], capsys)
    assert code == 0, err

    def no_nan(name):
        raise AssertionError(f"{name} in the JSON")

    data = json.loads(out, parse_constant=no_nan)
    assert set(data) == {"choices", "target", "score", "skipped"}
    assert data["target"]["shipped"] == "frozenlab/data/report_tables.json"
    assert data["score"]["columns"] == list(FIT_COLUMNS)
    assert len(data["choices"]) == 3 and len(data["skipped"]) == 3
    for choice in data["choices"]:
        assert {"lake", "algorithm", "setting", "score", "runner_up", "margin", "settings",
                "ranking", "cells", "chosen_share", "identified", "near",
                "leave_one_out"} <= set(choice)
        assert choice["ranking"][0] == {"setting": choice["setting"], "score": choice["score"]}
        assert choice["runner_up"] == choice["ranking"][1]
        assert choice["margin"] == pytest.approx(choice["runner_up"]["score"] - choice["score"])
        assert 0 <= choice["chosen_share"] <= 1
        assert choice["score"] == pytest.approx(sum(c["score"] for c in choice["cells"]))
        for cell in choice["cells"]:
            assert set(cell["target"]) == set(cell["ours"]) == set(cell["inside"]) == set(COLUMNS)
            for key, entry in cell["ours"].items():
                assert entry["of"] == 3 and len(entry["runs"]) == 3
                assert entry["score"] == pytest.approx(runs_score(
                    cell["target"][key], [math.nan if v is None else v for v in entry["runs"]]))


# --------------------------------------------------------------------------- constructed grids
def frame(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows)


def run_row(env, setting, seed, reach, episodes, length=6.0, alg="sarsa", lake="4x4", cut=0.0):
    return {"lake": lake, "environment": env, "algorithm": alg, "setting": setting,
            "seed": seed, "ratio_reaching": reach, "ratio_falling": 1 - reach - cut,
            "ratio_cut": cut, "episodes_to_plateau": episodes, "final_path_length": length,
            "shortest_path_length": 6}


def test_falling_is_compared_with_falling_plus_cut():
    results = frame([run_row("original", "s", i, 0.5, 100.0, cut=0.2) for i in range(3)])
    [grid] = build_grids(results, parse_target({"tables": {"sarsa": {"4x4": {
        "original": [0.5, 0.5, 100, 6]}}}}, "t"))[0]
    assert grid.values["ratio_falling"][0, 0] == pytest.approx([0.5, 0.5, 0.5])
    assert grid.values["ratio_cut"][0, 0] == pytest.approx([0.2, 0.2, 0.2])


def test_a_setting_sums_over_the_environments_in_both():
    rows = []
    for setting, reach in (("a", 0.9), ("b", 0.6)):
        for env in ("original", "reshaped"):
            rows += [run_row(env, setting, s, reach + 0.01 * s, 50.0 + s) for s in range(3)]
    results = frame(rows)
    # the target has original (a's median) and slippery (not in the study); reshaped is not in it
    target = parse_target({"tables": {"sarsa": {"4x4": {
        "original": [0.91, 0.09, 51, 6], "slippery": [0.0, 1.0, None, None]}}}}, "t")
    [choice] = calibrate(results, target).choices
    assert choice.setting == "a"
    assert [c["environment"] for c in choice.cells] == ["original"]
    assert choice.unused_environments == ["slippery"]
    # a: reaching and episodes at the median (0), the length 6 equal on all three seeds:
    # p = 1/2 -> 0; b: reaching beyond all (1), the rest as a
    assert dict(choice.ranking) == pytest.approx({"a": 0.0, "b": 1.0})
    # a tie goes to the first setting in grid order
    even = frame([run_row("original", setting, s, 0.5, 50.0) for setting in ("b", "a")
                  for s in range(2)])
    tie = parse_target({"tables": {"sarsa": {"4x4": {"original": [0.5, 0.5, 50, 6]}}}}, "t")
    assert [s for s, _ in calibrate(even, tie).choices[0].ranking] == ["b", "a"]


def test_never_is_scored_by_the_share_that_found_one():
    nan = math.nan
    rows = [run_row("original", "half", i, 0.0, e, length=nan)
            for i, e in enumerate([100.0, nan, 300.0, nan])]
    rows += [run_row("original", "none", i, 0.0, nan, length=nan) for i in range(4)]
    target = parse_target({"tables": {"sarsa": {"4x4": {
        "original": [0.0, 1.0, None, None]}}}}, "t")
    [choice] = calibrate(frame(rows), target).choices
    # reaching 0 on every seed: p = 1/2; never: 2 of 4 found one -> 0.5, and no length (0)
    assert dict(choice.ranking) == pytest.approx({"none": 0.0, "half": 0.5})


def test_incompatible_settings_are_not_chosen_and_none_left_is_not_comparable():
    from frozenlab.calibration_protocol import screen

    rows = [run_row("original", "circles", i, 0.5, 100.0, cut=0.3) for i in range(3)]
    rows += [run_row("original", "ends", i, 0.2, 100.0) for i in range(3)]
    target = parse_target({"tables": {"sarsa": {"4x4": {
        "original": [0.5, 0.5, 100, 6]}}}}, "t")
    grids, _ = build_grids(frame(rows), target)
    statuses = screen(grids[0], 1000)
    assert [s["status"] for s in statuses] == ["unchecked", "compatible"]
    [choice] = calibrate(frame(rows), target, grids).choices
    assert choice.setting == "ends" and choice.compatible == 1
    grids[0].compatible[:] = False
    [choice] = calibrate(frame(rows), target, grids).choices
    assert choice.setting is None and choice.checks["fallback"] == "circles"
    assert screen(grids[0], None)[0]["status"] == "compatible"  # a step limit: no protocol


def test_inside_the_interval_against_numpy():
    gen = np.random.default_rng(7)
    for trial in range(20):
        n = int(gen.integers(3, 12))
        reach = gen.uniform(0.3, 0.9, n)
        results = frame([run_row("original", "s", i, float(reach[i]), 100.0) for i in range(n)])
        target = parse_target({"tables": {"sarsa": {"4x4": {
            "original": [0.5, 0.5, 100, 6]}}}}, "t")
        [grid] = build_grids(results, target)[0]
        entry = aggregate_row(grid, 0, 0)["ratio_reaching"]
        lo, hi = numpy_interval(reach)
        assert entry["low"] == pytest.approx(lo, rel=1e-12)
        assert entry["high"] == pytest.approx(hi, rel=1e-12)
        for t in (lo - 1e-6, (lo + hi) / 2, hi + 1e-6):
            assert inside(t, entry) == (lo <= t <= hi), (trial, t)


# --------------------------------------------------------------------------- refusals
def bad_files(tmp_path):
    good_row = [0.9, 0.1, 100, 6]
    cases = {
        "missing": (None, "does not exist"),
        "not JSON": ("{tables: ", "not valid JSON"),
        "not an object": ("[1, 2]", "expected a JSON object"),
        "no tables": ('{"source": "x"}', "tables: missing"),
        "tables a list": ('{"tables": []}', "tables: expected an object"),
        "unknown algorithm": ({"tables": {"ppo": {"4x4": {"original": good_row}}}},
                              "tables.ppo: unknown algorithm"),
        "short row": ({"tables": {"mc": {"4x4": {"original": [0.9, 0.1, 100]}}}},
                      "tables.mc.4x4.original: expected a list of 4 entries"),
        "ratio above 1": ({"tables": {"mc": {"4x4": {"original": [1.5, 0.1, 100, 6]}}}},
                          "tables.mc.4x4.original[0] (ratio_reaching): expected a share"),
        "null ratio": ({"tables": {"mc": {"4x4": {"original": [0.9, None, 100, 6]}}}},
                       "tables.mc.4x4.original[1] (ratio_falling): expected a share"),
        "text episode": ({"tables": {"mc": {"4x4": {"original": [0.9, 0.1, "many", 6]}}}},
                         "tables.mc.4x4.original[2] (episode_number): expected a number >= 1"),
        "negative length": ({"tables": {"mc": {"4x4": {"original": [0.9, 0.1, 100, -1]}}}},
                            "tables.mc.4x4.original[3] (episode_length): expected a number >= 0"),
        "wrong columns": ({"columns": ["a"], "tables": {"mc": {"4x4": {"original": good_row}}}},
                          "columns: expected"),
        "algorithm not in the study": (
            {"tables": {"expected_sarsa": {"4x4": {"original": good_row}}}},
            "tables.expected_sarsa: algorithm 'expected_sarsa' is not in the study"),
        "lake not in the study": ({"tables": {"mc": {"8x8": {"original": good_row}}}},
                                  "tables.mc.8x8: lake '8x8' is not in the study (it has 4x4)"),
        "no environment in the study": (
            {"tables": {"mc": {"4x4": {"slippery": good_row}}}},
            "tables.mc.4x4: none of its environments (slippery) is in the study"),
    }
    for name, (content, expected) in cases.items():
        path = tmp_path / f"{name.replace(' ', '_')}.json"
        if content is not None:
            path.write_text(content if isinstance(content, str) else json.dumps(content))
        yield name, path, expected


def test_bad_targets_get_one_line(grid, tmp_path, capsys):
    names = []
    for name, path, expected in bad_files(tmp_path):
        code, out, err = run_cli(["calibrate", grid, "--target", path], capsys)
        assert code != 0, name
        line = one_line_error(err)
        assert f"target file {str(path)!r}" in line, (name, line)
        assert expected in line, (name, line)
        assert out == "", name
        names.append(name)
    assert len(names) == 15


def test_bad_study_directories_get_one_line(grid, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    (tmp_path / "file.txt").write_text("x")
    unfinished = tmp_path / "unfinished"
    shutil.copytree(grid, unfinished)
    sorted((unfinished / "runs").glob("batch-*.parquet"))[0].unlink()
    cases = [(tmp_path / "nowhere", "does not exist"),
             (tmp_path / "file.txt", "is not a directory"),
             (tmp_path / "empty", "not a frozenlab study directory"),
             (unfinished, "is not finished")]
    for directory, expected in cases:
        code, out, err = run_cli(["calibrate", directory], capsys)
        assert code != 0
        assert expected in one_line_error(err), directory


def test_the_command_in_a_subprocess(grid, tmp_path):
    done = subprocess.run(frozenlab_cmd("calibrate", str(grid), "--target",
                                        str(tmp_path / "nope.json")),
                          capture_output=True, text=True)
    assert done.returncode == 1
    assert "does not exist" in one_line_error(done.stderr)
    done = subprocess.run(frozenlab_cmd("calibrate", "--help"), capture_output=True, text=True)
    assert done.returncode == 0 and "percentile" in done.stdout and "--target" in done.stdout


def test_pure_refusals():
    results = frame([run_row("original", "a", 0, 0.5, 10.0)])
    with pytest.raises(TargetError, match=r"tables\.sarsa\.10x10: lake '10x10'"):
        calibrate(results, parse_target({"tables": {"sarsa": {"10x10": {
            "original": [0.5, 0.5, None, None]}}}}, "t"))
    lenient = Target(shipped_target().tables, {}, strict=False, where="shipped")
    cal = calibrate(results, lenient)
    assert [(c.lake, c.algorithm) for c in cal.choices] == [("4x4", "sarsa")]
    assert len(cal.skipped) == 5
    with pytest.raises(TargetError, match="none of its"):
        calibrate(frame([run_row("original", "a", 0, 0.5, 10.0, alg="double_q")]), lenient)
    with pytest.raises(ValueError, match="lack the column"):
        calibrate(results.drop(columns="setting"), lenient)




def test_write_data_and_a_fitted_study_on_seeds_apart(grid, results, tmp_path, capsys):
    """--write-data writes the whole calibration; --write-study writes seeds none of which the
    grid ran (the grid has seeds 0-2, so --seeds 5 gives 3-7). The grid has a step limit, so
    no protocol applies: every setting is compatible and nothing is trained again."""
    data_path, study_path = tmp_path / "cal.json", tmp_path / "fitted.toml"
    code, out, err = run_cli(["calibrate", grid, "--check-protocol", "--write-data", data_path,
                              "--write-study", study_path, "--seeds", 5], capsys)
    assert code == 0, err
    data = json.loads(data_path.read_text())
    assert data["format"] == 1 and data["cap"] == {"chosen": None, "lakes": {}, "check": [],
                                                   "cap_limit": CAP_LIMIT}
    assert {c["algorithm"] for c in data["choices"]} == set(ALGORITHMS)
    assert data["not_comparable"] == []
    assert all(p["compatible_settings"] == 3 for p in data["protocol"])
    assert len(data["grid"]) == 3 * 3 * 3  # algorithms × settings × environments
    head = data["headline"]
    assert head["baseline"]["low"] <= head["baseline"]["median"] <= head["baseline"]["high"] \
        <= head["ceiling"] <= head["informative"]
    from frozenlab.study.config import read_study

    fitted = read_study(study_path)
    assert fitted.seeds == (3, 4, 5, 6, 7)
    assert set(fitted.seeds).isdisjoint(results["seed"])
    code, out, err = run_cli(["calibrate", grid, "--workers", -1], capsys)
    assert code == 2 and "--workers -1: expected a number of processes" in one_line_error(err)
