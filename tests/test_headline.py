"""The headline of the comparison with the report and its null (frozenlab.calibration.headline):
the null against a count by hand on a small constructed study, the free, untestable and
vacuous marks on constructed rows, and the PIT."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from frozenlab.calibration.headline import (
    headline,
    mark,
    null_counts,
    pit,
    printed,
    report_numbers,
    sentence,
)
from frozenlab.calibration_target import parse_target

NAN = math.nan


def runs(cells: dict) -> pd.DataFrame:
    """One row per seed: ``cells`` maps (algorithm, lake, environment) to per-seed lists of
    (reaching, episode number or NaN)."""
    rows = []
    for (algorithm, lake, env), seeds in cells.items():
        for seed, (reach, onset) in enumerate(seeds):
            rows.append({"run_id": f"{algorithm}-{lake}-{env}-{seed}", "algorithm": algorithm,
                         "lake": lake, "environment": env, "seed": seed, "episodes": 1000,
                         "ratio_reaching": reach, "ratio_falling": 1 - reach,
                         "episodes_to_plateau": onset, "final_path_length": 6.0,
                         "found_correct": True, "shortest_path_length": 6})
    return pd.DataFrame(rows)


def target(rows: dict):
    tables: dict = {}
    for (algorithm, lake, env), numbers in rows.items():
        tables.setdefault(algorithm, {}).setdefault(lake, {})[env] = numbers
    return parse_target({"tables": tables}, strict=False)


def test_the_null_against_a_count_by_hand():
    """Two rows, three seeds. Against the other two seeds (between their 2.5th and 97.5th
    percentiles), only the middle one of three distinct values lies within: row A's reaching
    has its middle at seed 1, its episode number at seed 2; row B's at seeds 2 and 0. A
    pseudo-report takes one seed per row: row A counts 0, 1, 1 for seeds 0, 1, 2, row B 1, 0, 1,
    so the count is 0 with probability 1/9, 1 with 4/9, 2 with 4/9: mean 4/3."""
    ours = runs({("sarsa", "4x4", "original"): [(0.2, 300), (0.5, 100), (0.8, 200)],
                 ("sarsa", "4x4", "valid"): [(0.1, 500), (0.3, 400), (0.2, 600)]})
    goal = target({("sarsa", "4x4", "original"): [0.5, 0.5, 150, 6],
                   ("sarsa", "4x4", "valid"): [0.9, 0.1, 450, 6]})
    numbers = report_numbers(ours, goal)
    assert [(n.environment, n.metric, n.trivial) for n in numbers] == [
        ("original", "ratio_reaching", False), ("original", "episodes_to_plateau", False),
        ("original", "final_path_length", True), ("valid", "ratio_reaching", False),
        ("valid", "episodes_to_plateau", False), ("valid", "final_path_length", True)]
    counted = [n for n in numbers if not n.trivial]
    count, _ = null_counts(counted, draws=30_000, seed=3, ci=False)
    share = np.bincount(count, minlength=3) / count.size
    np.testing.assert_allclose(share, [1 / 9, 4 / 9, 4 / 9], atol=0.01)
    assert count.mean() == pytest.approx(4 / 3, abs=0.02)
    # the report itself: A's 0.5 (seed 1's) and 150 within ours; B's 0.9 not, 450 within
    h = headline(ours, goal, draws=3000)
    assert h["within_runs"] == 3 and h["numbers"]["testable"] == 4
    assert h["numbers"]["trivial"] == 2 and h["trivial_within_runs"] == 2
    null = h["null_within_runs"]
    assert null["mean"] == pytest.approx(4 / 3, abs=0.06)
    assert null["p_value"] == 1.0  # every pseudo-report counts 2 or fewer
    assert (null["low"], null["high"]) == (0.0, 2.0)
    assert "3 of 4 informative report numbers" in sentence(h)


def test_free_untestable_and_vacuous_marks():
    ours = runs({
        # learns nothing: reaching 0, never a plateau
        ("mc", "10x10", "original"): [(0.0, NAN)] * 4,
        # spread wide: a middle 95% of reaching over half of [0, 1], of onsets over half of
        # the 1000 episodes
        ("mc", "10x10", "reshaped"): [(0.05, 100), (0.4, 400), (0.6, 600), (0.95, 900)],
        # narrow, and the report's episode number past our 1000 episodes
        ("mc", "10x10", "valid"): [(0.8, 200), (0.81, 210), (0.82, 220), (0.83, 230)],
    })
    ours.loc[ours["environment"] == "original", "found_correct"] = False  # no path either
    goal = target({("mc", "10x10", "original"): [0.0, 1.0, None, None],
                   ("mc", "10x10", "reshaped"): [0.5, 0.5, 500, 6],
                   ("mc", "10x10", "valid"): [0.815, 0.185, 80_000, 6]})
    marks = {(n.environment, n.metric): mark(n) for n in report_numbers(ours, goal)}
    nothing = marks[("original", "ratio_reaching")]
    assert nothing["within_runs"] and nothing["free"] and not nothing["vacuous"]
    never = marks[("original", "episodes_to_plateau")]
    assert never["within_runs"] and never["free"]
    assert marks[("original", "final_path_length")]["free"]  # the report's None length
    wide = marks[("reshaped", "ratio_reaching")]
    assert wide["within_runs"] and wide["vacuous"] and not wide["free"]
    assert wide["width"] == pytest.approx(np.percentile([.05, .4, .6, .95], 97.5)
                                          - np.percentile([.05, .4, .6, .95], 2.5))
    assert marks[("reshaped", "episodes_to_plateau")]["vacuous"]
    past = marks[("valid", "episodes_to_plateau")]
    assert past["untestable"] and not past["within_runs"]
    narrow = marks[("valid", "ratio_reaching")]
    assert narrow["within_runs"] and not narrow["vacuous"] and not narrow["free"]
    h = headline(ours, goal, draws=500)
    # counted: reaching ×3, onsets of original and reshaped, the None length; the 80,000 is
    # untestable and kept apart, the two lengths of 6 are trivial
    assert h["numbers"] == {**h["numbers"], "informative": 7, "testable": 6, "untestable": 1,
                            "trivial": 2}
    assert h["within_runs"] == 6
    assert h["free"]["count"] == 3 and h["free"]["within_runs_without"] == 3
    assert h["vacuous"]["count"] == 2 and h["vacuous"]["within_runs_without"] == 1
    assert [u["report"] for u in h["untestable"]] == [80_000]
    assert "1 more cannot be tested" in sentence(h)


def test_pit_and_the_print_rule():
    values = np.array([1.0, 2.0, 3.0, NAN])
    assert pit(0.5, values) == pytest.approx(0.5 / 5)           # below all: rank 0 of 5
    assert pit(2.0, values) == pytest.approx((1 + 0.5 + 0.5) / 5)
    assert pit(None, values) == pytest.approx((3 + 0.5 + 0.5) / 5)  # never: above the numbers
    ours = runs({("sarsa", "4x4", "original"): [(0.87859, 1234), (0.9, NAN)]})
    goal = target({("sarsa", "4x4", "original"): [0.8785, 0.1215, 1250, 6]})
    reach, onset, _ = report_numbers(ours, goal)
    assert reach.decimals == 2 and printed(0.87859, reach) == pytest.approx(0.8785)
    assert printed(1234.0, onset) == 1250.0 and printed(1234.0, onset, grain=100) == 1200.0
    assert printed(NAN, onset) is None
