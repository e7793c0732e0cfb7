"""``frozenlab calibrate``: on a small real grid study a target built from one setting's own
results picks that setting for every algorithm; the distance on hand-computed rows (nulls
included); the within-interval flags against a numpy bootstrap; bad targets and bad study
directories refused with one line; the ``--json`` schema."""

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
    NULL_PENALTY,
    POINTS_PER_DECADE,
    Target,
    TargetError,
    aggregate_row,
    calibrate,
    cell_distance,
    inside,
    parse_target,
    shipped_target,
)
from frozenlab.cli import main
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
    """A target row from a setting's own seeds, by the documented aggregation, computed here:
    mean ratios; the median episode number / length of the seeds that have one, null when fewer
    than half do."""
    row: list = [float(seeds["ratio_reaching"].mean()), float(seeds["ratio_falling"].mean())]
    for key in ("episodes_to_correct", "final_path_length"):
        x = seeds[key].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        row.append(float(np.median(x)) if 2 * x.size >= len(seeds) else None)
    return row


def own_target(results: pd.DataFrame, setting: str) -> dict:
    tables: dict = {}
    for (alg, lake, env), seeds in results[results["setting"] == setting].groupby(
            ["algorithm", "lake", "environment"], sort=False):
        tables.setdefault(alg, {}).setdefault(lake, {})[env] = own_row(seeds)
    return {"source": f"setting {setting} of the test grid", "tables": tables}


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
    for key in ("ratio_reaching", "ratio_falling", "episodes_to_correct", "final_path_length",
                "found_correct"):
        assert key in results.columns


def test_a_target_from_a_settings_own_results_picks_that_setting(results):
    settings = list(dict.fromkeys(results["setting"]))
    for setting in settings:
        target = parse_target(own_target(results, setting), "own")
        cal = calibrate(results, target)
        assert [(c.lake, c.algorithm) for c in cal.choices] == [("4x4", a) for a in ALGORITHMS]
        for choice in cal.choices:
            assert choice.setting == setting, (choice.algorithm, choice.ranking)
            assert choice.distance == pytest.approx(0.0, abs=1e-9)
            assert [c["environment"] for c in choice.cells] == list(ENVIRONMENTS)
            assert choice.runner_up is not None and choice.runner_up[1] > 0
            assert {s for s, _ in choice.ranking} == set(settings)


def test_the_command_picks_the_setting_of_a_target_file(grid, results, tmp_path, capsys):
    setting = list(dict.fromkeys(results["setting"]))[1]  # not the first: no tie-break luck
    path = tmp_path / "target.json"
    path.write_text(json.dumps(own_target(results, setting)))
    code, out, err = run_cli(["calibrate", grid, "--target", path, "--json"], capsys)
    assert code == 0, err
    data = json.loads(out)
    assert [c["setting"] for c in data["choices"]] == [setting] * 3
    assert all(c["distance"] == pytest.approx(0, abs=1e-9) for c in data["choices"])
    code, out, err = run_cli(["calibrate", grid, "--target", path], capsys)
    assert code == 0, err
    for alg in ALGORITHMS:
        assert f"4x4 {alg}: {setting}  distance 0.0 over 3 environments" in out
    assert "distance: sum over the environments" in out


def test_the_default_target_is_the_reports_tables(grid, capsys):
    code, out, err = run_cli(["calibrate", grid], capsys)
    assert code == 0, err
    assert out.startswith("target: frozenlab/data/report_tables.json (the ME5406")
    for alg in ALGORITHMS:  # the report's 10x10 tables are skipped: the study has no 10x10
        assert f"skipped: {alg} on 10x10 (lake not in the study)" in out
    assert "of 36 target numbers inside our 95% intervals" in out
    assert shipped_target().tables["mc"]["4x4"]["original"] == {
        "ratio_reaching": 0.856, "ratio_falling": 0.144, "episodes_to_correct": 1500.0,
        "final_path_length": 6.0}


def test_json_schema(grid, capsys):
    code, out, err = run_cli(["calibrate", grid, "--json"], capsys)
    assert code == 0, err

    def no_nan(name):
        raise AssertionError(f"{name} in the JSON")

    data = json.loads(out, parse_constant=no_nan)
    assert set(data) == {"choices", "target", "distance", "skipped"}
    assert data["target"]["shipped"] == "frozenlab/data/report_tables.json"
    assert "log10" in data["distance"]["definition"]
    assert data["distance"]["null_penalty"] == NULL_PENALTY
    assert len(data["choices"]) == 3 and len(data["skipped"]) == 3
    for choice in data["choices"]:
        assert {"lake", "algorithm", "setting", "distance", "runner_up", "settings", "ranking",
                "cells"} <= set(choice)
        assert isinstance(choice["setting"], str) and isinstance(choice["distance"], float)
        assert choice["ranking"][0] == {"setting": choice["setting"],
                                        "distance": choice["distance"]}
        assert choice["runner_up"] == choice["ranking"][1]
        assert choice["settings"] == 3
        assert choice["distance"] == pytest.approx(sum(c["distance"] for c in choice["cells"]))
        for cell in choice["cells"]:
            assert set(cell) >= {"environment", "target", "ours", "inside", "distance", "terms"}
            assert set(cell["target"]) == set(cell["ours"]) == set(cell["inside"]) == set(COLUMNS)
            assert all(isinstance(v, bool) for v in cell["inside"].values())
            assert cell["distance"] == pytest.approx(sum(cell["terms"].values()))
            for entry in cell["ours"].values():
                assert {"value", "mean", "low", "high", "n", "of"} <= set(entry)
                assert entry["of"] == 3
                if entry["mean"] is not None:
                    assert entry["low"] <= entry["mean"] <= entry["high"]


# --------------------------------------------------------------------------- the distance
ROW = {"ratio_reaching": 0.9, "ratio_falling": 0.1, "episodes_to_correct": 1000.0,
       "final_path_length": 6.0}
NEVER = {"ratio_reaching": 0.0, "ratio_falling": 1.0, "episodes_to_correct": None,
         "final_path_length": None}


@pytest.mark.parametrize("target,ours,expected", [
    # 10 + 5 points, a factor of 10 (25 points), 2 moves
    (ROW, {"ratio_reaching": 0.8, "ratio_falling": 0.15, "episodes_to_correct": 100.0,
           "final_path_length": 8.0}, 10 + 5 + 25 + 2),
    (ROW, dict(ROW), 0.0),
    # a factor of 2 on the log scale: 25·log10(2)
    (ROW, {**ROW, "episodes_to_correct": 2000.0}, POINTS_PER_DECADE * math.log10(2)),
    # never on both sides: only the ratios count
    (NEVER, {"ratio_reaching": 0.02, "ratio_falling": 0.5, "episodes_to_correct": None,
             "final_path_length": None}, 2 + 50),
    # never in the target, found by us: the null penalty twice
    (NEVER, {"ratio_reaching": 0.0, "ratio_falling": 1.0, "episodes_to_correct": 300.0,
             "final_path_length": 18.0}, 2 * NULL_PENALTY),
    # found in the target, never by us
    (ROW, {**ROW, "episodes_to_correct": None, "final_path_length": None}, 100.0),
    # a path but no episode number on one side only
    (ROW, {**ROW, "episodes_to_correct": None}, 50.0),
])
def test_cell_distance_by_hand(target, ours, expected):
    total, terms = cell_distance(target, ours)
    assert total == pytest.approx(expected)
    assert total == pytest.approx(sum(terms.values()))
    assert set(terms) == set(COLUMNS)


def frame(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=["lake", "environment", "algorithm", "setting", "seed",
                                       *COLUMNS])


def run_row(env, setting, seed, reach, episodes, length=6.0, alg="sarsa", lake="4x4"):
    return {"lake": lake, "environment": env, "algorithm": alg, "setting": setting,
            "seed": seed, "ratio_reaching": reach, "ratio_falling": 1 - reach,
            "episodes_to_correct": episodes, "final_path_length": length}


def test_aggregation_median_and_the_half_rule():
    nan = math.nan
    four = frame([run_row("original", "s", i, 0.5, e, p)
                  for i, (e, p) in enumerate([(100, 6), (400, 8), (nan, nan), (nan, nan)])])
    agg = aggregate_row(four)
    assert agg["ratio_reaching"]["value"] == pytest.approx(0.5)
    assert agg["episodes_to_correct"]["value"] == 250.0  # median of the two that found one
    assert agg["episodes_to_correct"]["mean"] == 250.0
    assert agg["final_path_length"]["value"] == 7.0
    assert (agg["episodes_to_correct"]["n"], agg["episodes_to_correct"]["of"]) == (2, 4)
    one = frame([run_row("original", "s", i, 0.5, e) for i, e in enumerate([100, nan, nan, nan])])
    assert aggregate_row(one)["episodes_to_correct"]["value"] is None  # 1 of 4: never
    assert aggregate_row(one)["episodes_to_correct"]["mean"] == 100.0


def test_a_setting_sums_over_the_environments_in_both(capsys):
    rows = []
    for setting, reach in (("a", 0.9), ("b", 0.6)):
        for env in ("original", "reshaped"):
            rows += [run_row(env, setting, s, reach + 0.01 * s, 50.0) for s in range(3)]
    results = frame(rows)
    # the target has original (near a) and slippery (not in the study); reshaped is not in it
    target = parse_target({"tables": {"sarsa": {"4x4": {
        "original": [0.91, 0.09, 50, 6], "slippery": [0.0, 1.0, None, None]}}}}, "t")
    cal = calibrate(results, target)
    [choice] = cal.choices
    assert choice.setting == "a"
    assert [c["environment"] for c in choice.cells] == ["original"]
    assert choice.unused_environments == ["slippery"]
    assert choice.distance == pytest.approx(0.0, abs=1e-9)
    assert dict(choice.ranking)["b"] == pytest.approx(2 * 100 * (0.91 - 0.61))
    # a tie goes to the first setting in grid order (binary-exact shares: an exact tie)
    even = frame([run_row("original", setting, s, reach, 50.0)
                  for setting, reach in (("b", 0.75), ("a", 0.25)) for s in range(2)])
    tie = parse_target({"tables": {"sarsa": {"4x4": {"original": [0.5, 0.5, 50, 6]}}}}, "t")
    ranking = calibrate(even, tie).choices[0].ranking
    assert ranking == [("b", 50.0), ("a", 50.0)]


# --------------------------------------------------------------------------- inside the interval
def test_inside_flags_against_numpy():
    gen = np.random.default_rng(7)
    checked = 0
    for trial in range(40):
        n = int(gen.integers(2, 12))
        reach = gen.uniform(0.3, 0.9, n)
        episodes = gen.lognormal(6, 0.5, n).round()
        episodes[gen.random(n) < 0.3] = np.nan
        seeds = frame([run_row("original", "s", i, float(reach[i]), float(episodes[i]))
                       for i in range(n)])
        agg = aggregate_row(seeds)
        for key, x in (("ratio_reaching", reach), ("episodes_to_correct", episodes)):
            if not np.isfinite(x).any():
                continue
            lo, hi = numpy_interval(x)
            rel = dict(rel=1e-12, abs=1e-15)
            assert agg[key]["low"] == pytest.approx(lo, **rel)
            assert agg[key]["high"] == pytest.approx(hi, **rel)
            eps = 1e-9 * max(1.0, abs(hi))  # clear of the last-bit rounding of either side
            for t in (lo + eps, hi - eps, lo - eps, hi + eps, (lo + hi) / 2,
                      float(np.nanmean(x)), float(gen.uniform(lo - 1, hi + 1))):
                if lo < hi or t in (lo - eps, hi + eps):
                    assert inside(t, agg[key]) == (lo <= t <= hi), (trial, key, t, lo, hi)
                    checked += 1
            assert inside(agg[key]["low"], agg[key]) and inside(agg[key]["high"], agg[key])
    assert checked > 300


def test_inside_for_never_and_for_no_values():
    nan = math.nan
    none = aggregate_row(frame([run_row("o", "s", i, 0.0, nan, nan) for i in range(5)]))
    assert inside(None, none["episodes_to_correct"])        # never, and we never did
    assert not inside(1000.0, none["episodes_to_correct"])  # a number we have no value for
    all_found = aggregate_row(frame([run_row("o", "s", i, 0.5, 100.0 + i) for i in range(5)]))
    assert not inside(None, all_found["episodes_to_correct"])  # never, but every seed found one
    # 1 of 20 found one: 0 lies in the bootstrap interval of the share (numpy: P(no draw) > 2.5%)
    few = aggregate_row(frame([run_row("o", "s", i, 0.1, 500.0 if i == 0 else nan)
                               for i in range(20)]))
    share = (np.arange(20) == 0).astype(float)
    lo, _ = numpy_interval(share)
    assert lo == 0.0 and inside(None, few["episodes_to_correct"])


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
    assert done.returncode == 0 and "log10" in done.stdout and "--target" in done.stdout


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


def test_a_large_grid_ranks_quickly_and_skips_incomplete_settings():
    import time

    gen = np.random.default_rng(3)
    n_settings, seeds = 1500, 20
    rows = []
    for k in range(n_settings):
        for env in ("original", "reshaped", "valid"):
            if k == 7 and env == "valid":
                continue  # setting s7 lacks an environment: not ranked
            reach = gen.uniform(0, 1, seeds)
            episodes = np.where(gen.random(seeds) < 0.8, gen.integers(10, 3000, seeds), np.nan)
            rows += [run_row(env, f"s{k}", i, float(reach[i]), float(episodes[i]))
                     for i in range(seeds)]
    results = frame(rows)
    target = parse_target({"tables": {"sarsa": {"4x4": {
        env: [0.5, 0.5, 300, 6] for env in ("original", "reshaped", "valid")}}}}, "t")
    start = time.perf_counter()
    [choice] = calibrate(results, target).choices
    assert time.perf_counter() - start < 20
    assert len(choice.ranking) == n_settings - 1 and "s7" not in dict(choice.ranking)
    distances = [d for _, d in choice.ranking]
    assert distances == sorted(distances) and choice.distance == distances[0]
    # the ranking's distances are those of the full aggregation
    best = results[results["setting"] == choice.setting]
    assert choice.distance == pytest.approx(sum(
        cell_distance(target.tables["sarsa"]["4x4"][env],
                      {k: v["value"] for k, v in aggregate_row(
                          best[best["environment"] == env]).items()})[0]
        for env in ("original", "reshaped", "valid")))
