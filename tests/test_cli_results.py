"""``frozenlab results DIR``: per group, the means pandas computes from the same results, the
bootstrap interval of :func:`frozenlab.metrics.bootstrap_ci`, and the count of runs; the table,
JSON and CSV agree; bad input is one line."""

from __future__ import annotations

import csv
import io
import json
import math

import pandas as pd
import pytest

from frozenlab.cli import main
from frozenlab.metrics import bootstrap_ci
from frozenlab.study import load_results, parse_study, run_study
from helpers import one_line_error, snapshot

# Short runs, so that some find no correct policy (the metrics that need one average fewer).
STUDY = """
name = "small"
seeds = 4
algorithms = ["sarsa", "q_learning"]
episodes = 40
lakes = ["4x4"]
[environments]
original = {}
reshaped = { rewards = "reshaped" }
[hyperparameters.default]
alpha = [0.1, 0.5]
epsilon = "linear:1:0.01:50%"
"""
#: Each metric of the command and the summary column it averages.
SOURCES = {"ratio_reaching": "ratio_reaching", "ratio_falling": "ratio_falling",
           "episodes_to_correct": "episodes_to_correct",
           "final_path_length": "final_path_length", "share_correct": "found_correct"}


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("results") / "small"
    run_study(parse_study(STUDY), out, workers=1, progress=False, notice=lambda line: None)
    return out


def _json(capsys, *args) -> list[dict]:
    assert main(["results", *map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _by_pandas(df: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    """The means per group, computed by pandas alone (a missing value is skipped)."""
    numbers = df[by].copy()
    for name, source in SOURCES.items():
        numbers[name] = pd.to_numeric(df[source].astype(object).where(df[source].notna()),
                                      errors="raise").astype(float)
    grouped = numbers.groupby(by, sort=False)
    means = grouped[list(SOURCES)].mean()
    counts = grouped[list(SOURCES)].count().add_suffix("_n")
    return means.join(counts).join(grouped.size().rename("runs"))


@pytest.mark.parametrize("by", [None, "algorithm", "algorithm,alpha.start",
                                "environment,seed"])
def test_the_means_are_pandas_means_of_the_same_results(study_dir, capsys, by):
    rows = _json(capsys, study_dir, *(["--by", by] if by else []))
    columns = by.split(",") if by else ["lake", "environment", "algorithm", "setting"]
    df = load_results(study_dir)
    expected = _by_pandas(df, columns)
    assert len(rows) == len(expected)
    assert sum(r["runs"] for r in rows) == len(df) == 32
    some_missing = False
    for row, (key, want) in zip(rows, expected.iterrows(), strict=True):
        keys = key if isinstance(key, tuple) else (key,)
        assert [row[c] for c in columns] == list(keys)  # the groups in the study's order
        assert list(row)[:len(columns) + 1] == [*columns, "runs"]
        assert row["runs"] == want["runs"]
        for name in SOURCES:
            assert row[f"{name}_n"] == want[f"{name}_n"]
            some_missing |= row[f"{name}_n"] < row["runs"]
            if want[f"{name}_n"] == 0:
                assert row[f"{name}_mean"] is None and row[f"{name}_low"] is None
                continue
            assert math.isclose(row[f"{name}_mean"], want[name], rel_tol=1e-12, abs_tol=1e-12)
            assert row[f"{name}_low"] <= row[f"{name}_mean"] <= row[f"{name}_high"]
    assert some_missing  # the short runs exercise the runs without a correct policy


def test_the_interval_is_the_projects_bootstrap(study_dir, capsys):
    rows = _json(capsys, study_dir, "--by", "algorithm")
    df = load_results(study_dir)
    for row in rows:
        values = df.loc[df["algorithm"] == row["algorithm"], "ratio_reaching"].to_numpy(float)
        mean, low, high = bootstrap_ci(values)
        assert (row["ratio_reaching_low"], row["ratio_reaching_high"]) == (low, high)
        assert low < high  # 16 runs that differ: an interval of some width
        # the share correct is the share of runs whose found_correct is true
        found = df.loc[df["algorithm"] == row["algorithm"], "found_correct"]
        assert row["share_correct_mean"] == pytest.approx(found.astype(bool).mean())


def test_csv_and_table_agree_with_json(study_dir, capsys):
    rows = _json(capsys, study_dir)
    assert main(["results", str(study_dir), "--csv"]) == 0
    read = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(read) == len(rows)
    for row, line in zip(rows, read, strict=True):
        assert list(line) == list(row)
        for key, value in row.items():
            if value is None:
                assert line[key] == ""
            elif isinstance(value, float):
                assert float(line[key]) == value
            else:
                assert line[key] == str(value)
    assert main(["results", str(study_dir)]) == 0
    table = capsys.readouterr().out
    head = table.splitlines()[0]
    # printed to a pipe: one line a row, nothing folded or cut ("…"); the one lake said once
    assert head.startswith("small in ") and head.endswith("; lake 4x4") and "…" not in table
    cells = [[c.strip() for c in line.split("│")[1:-1]] for line in table.splitlines()
             if line.startswith("│")]
    assert len(cells) == len(rows)
    for i, (row, line) in enumerate(zip(rows, cells, strict=True), 1):
        # the row's number leads, for its train line under the table
        assert line[:5] == [str(i), row["environment"], row["algorithm"], row["setting"],
                            str(row["runs"])]
        mean, low, high = (100 * row[f"ratio_reaching_{p}"] for p in ("mean", "low", "high"))
        assert line[5] == f"{mean:.1f} [{low:.1f}, {high:.1f}]"
        n, runs = row["episodes_to_correct_n"], row["runs"]
        assert line[7].endswith(f"({n}/{runs} runs)") == (n < runs)
        assert f"\n{i:>{len(str(len(rows)))}}  {row['train']}\n" in table


@pytest.mark.parametrize("args,needle", [
    (["--by", "algo"], "--by 'algo': unknown column 'algo'"),
    (["--by", "ratio_reaching"], "is a metric"),
    (["--by", "found_correct"], "is a metric"),
    (["--by", ""], "expected column names joined with ','"),
    (["--by", "lake,,seed"], "expected column names joined with ','"),
    (["--by", "lake,lake"], "column 'lake' given twice"),
    (["--json", "--csv"], "give one of them"),
])
def test_bad_options_are_one_line(study_dir, capsys, args, needle):
    assert main(["results", str(study_dir), *args]) != 0
    assert needle in one_line_error(capsys.readouterr().err)


def test_bad_directories_are_one_line(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    text = tmp_path / "notes.txt"
    text.write_text("no study\n")
    before = snapshot(tmp_path)
    for path, needle in ((tmp_path / "missing", "does not exist"),
                         (text, "is not a directory"), (empty, "not a frozenlab study")):
        assert main(["results", str(path)]) != 0
        assert needle in one_line_error(capsys.readouterr().err)
    assert snapshot(tmp_path) == before


def test_groups_keep_their_first_appearance_order_and_a_missing_key():
    """``group_rows`` on a frame made by hand: groups in the order they first appear, a group
    whose key is missing (NaN) kept as one group, each group's values in the frame's order
    (the bootstrap depends on it), and no rows for an empty frame."""
    from frozenlab.study.groups import group_rows

    nan = math.nan
    df = pd.DataFrame({"k": ["b", "a", None, "b", None, "a", "b"],
                       "x": [1.0, 2.0, 3.0, 4.0, nan, 6.0, 10.0]})
    rows = group_rows(df, ["k"], [("x", "x")])
    assert [r["k"] for r in rows] == ["b", "a", None]
    assert [r["runs"] for r in rows] == [3, 2, 2] and [r["x_n"] for r in rows] == [3, 2, 1]
    for row, values in zip(rows, ([1.0, 4.0, 10.0], [2.0, 6.0], [3.0, nan]), strict=True):
        mean, low, high = bootstrap_ci(values)
        assert (row["x_mean"], row["x_low"], row["x_high"]) == (mean, low, high)
    assert rows[0]["x_mean"] == 5.0 and rows[2]["x_low"] == rows[2]["x_high"] == 3.0
    assert group_rows(df.iloc[:0], ["k"], [("x", "x")]) == []


def test_a_path_length_counts_only_where_the_policy_is_correct():
    """On a slippery lake a policy that falls also has a finite expected length: as in the
    report's tables (``metrics.CONDITIONAL``), the final path length and the episodes to a
    correct policy average only the runs whose policy is correct (review of issue 19: the
    table of every setting said 6.292e+05 where the main table said never)."""
    from frozenlab.study.groups import group_rows

    df = pd.DataFrame({"k": ["a"] * 3, "found_correct": [True, False, None],
                       "final_path_length": [10.0, 629_200.0, 50.0],
                       "episodes_to_correct": [100.0, math.nan, math.nan],
                       "ratio_reaching": [0.5, 0.0, 0.1]})
    (row,) = group_rows(df, ["k"], [("path", "final_path_length"),
                                    ("episodes", "episodes_to_correct"),
                                    ("reaching", "ratio_reaching")])
    assert (row["path_mean"], row["path_n"]) == (10.0, 1)
    assert (row["episodes_mean"], row["episodes_n"]) == (100.0, 1)
    assert row["reaching_n"] == 3 and row["reaching_mean"] == pytest.approx(0.2)
