"""The tables' new marks and their reading, on constructed results whose answers are worked out
by hand: the trivial mark (an episode length at the shortest path), the report's falling
against our falling + cut where episodes are cut, cells not comparable (the calibration's
``not_comparable``, and results without a metric: "no data"), the headline's counts and the
calibration's baseline and ceiling beside it, and the generated reading's sentences."""

from __future__ import annotations

import math
from io import StringIO

import numpy as np
import pandas as pd
import pytest

from frozenlab.report.calibration_file import (
    check_calibration,
    kept_calibration,
    load_calibration,
    table_part,
)
from frozenlab.report.reading import reading
from frozenlab.report.reference import reference_cell
from frozenlab.report.table_data import (
    build_tables,
    headline_counts,
    parse_value_counts,
)
from frozenlab.report.tables import (
    NOT_COMPARABLE_MARK,
    headline,
    headline_context,
    table_blocks,
    tables_csv,
    tables_markdown,
    tables_preamble,
)
from independent import numpy_interval

NAN = math.nan
SHORTEST = {"4x4": 6, "10x10": 18}


def seeds(algorithm, lake, environment, *, reach, fall, cut=None, stable, first, end,
          length, found=None) -> list[dict]:
    """One row per seed, every column given per seed (``cut`` 0 when None)."""
    n = len(reach)
    cut = [0.0] * n if cut is None else cut
    found = [not math.isnan(e) for e in end] if found is None else found
    return [{"run_id": f"{algorithm}-{lake}-{environment}-{i}", "algorithm": algorithm,
             "lake": lake, "environment": environment, "seed": i, "ratio_reaching": reach[i],
             "ratio_falling": fall[i], "ratio_cut": cut[i], "ratio_timeout": cut[i],
             "episodes_to_stable": stable[i], "first_correct": first[i],
             "episodes_to_correct": end[i], "final_path_length": length[i],
             "found_correct": found[i], "stable_window": 100, "stable_level": 0.8,
             "step_cap": 1000, "shortest_path_length": SHORTEST[lake]} for i in range(n)]


def row(tables, metric, algorithm="sarsa", lake="4x4", environment="original") -> dict:
    rows = tables[(tables["algorithm"] == algorithm) & (tables["lake"] == lake)
                  & (tables["environment"] == environment) & (tables["metric"] == metric)]
    assert len(rows) == 1
    return rows.iloc[0].to_dict()


def constant(algorithm, lake, environment, *, reach, fall, cut=0.0, stable, first, end,
             lengths=(6, 6, 6)) -> list[dict]:
    """Three seeds alike but for their final path lengths: each number's interval and the
    middle 95% of its single runs are that number."""
    k = len(lengths)
    return seeds(algorithm, lake, environment, reach=[reach] * k, fall=[fall] * k,
                 cut=[cut] * k, stable=[stable] * k, first=[first] * k, end=[end] * k,
                 length=[float(v) for v in lengths])


def study() -> pd.DataFrame:
    """SARSA and Q-learning on 4x4 (the report's Tables 3 and 5), numbers set against the
    report's rows (SARSA: [0.928, 0.072, 1000, 6], [0.9345, 0.0655, 1000, 6],
    [0.925, 0.075, 1250, 6]; Q-learning: [0.9215, 0.0785, 1000, 6], [0.926, 0.074, 1000, 6],
    [0.9375, 0.0625, 900, 6]):

    - SARSA original: both ratios at the report's; reshaped: both 1.0 point off; valid: both
      5.0 points off, its falling 0.115 + cut 0.01 = 0.125 (the only cut);
    - SARSA's stable reading 300 (off the report's 1000 and 1250), first correct 100, correct
      to the end 2000 (valid: 1200, below the report's 1250); reshaped ends on 6, 8, 6 moves;
    - Q-learning at the report's ratios, stable reading 1000 (at the report's 1000, 1000, off
      its 900), first correct 50, correct to the end 1500."""
    rows = []
    rows += constant("sarsa", "4x4", "original", reach=0.928, fall=0.072, stable=300, first=100,
                     end=2000)
    rows += constant("sarsa", "4x4", "reshaped", reach=0.9245, fall=0.0755, stable=300,
                     first=100, end=2000, lengths=(6, 8, 6))
    rows += constant("sarsa", "4x4", "valid", reach=0.875, fall=0.115, cut=0.01, stable=300,
                     first=100, end=1200)
    for env in ("original", "reshaped", "valid"):
        ref = reference_cell("q_learning", "4x4", env)
        rows += constant("q_learning", "4x4", env, reach=ref["ratio_reaching"],
                         fall=ref["ratio_falling"], stable=1000, first=50, end=1500)
    return pd.DataFrame(rows)


CALIBRATION = {
    "format": 1,
    "study": {"name": "calibration", "seeds": [1000, 1001, 1002, 1003], "step_cap": 1000},
    "headline": {"informative": 54, "ceiling": 27,
                 "baseline": {"median": 4.0, "low": 1, "high": 9, "draws": 1000},
                 "unreachable": [{"lake": "10x10", "algorithm": "q_learning",
                                  "environment": "reshaped", "metric": "ratio_reaching"}]},
    "not_comparable": [{"lake": "4x4", "algorithm": "q_learning",
                        "why": "no setting of the grid cuts at most 1% of episodes at 10^4"}],
}


# --------------------------------------------------------------------------- the marks
def test_trivial_mark():
    """A length equal to the shortest path is trivial; the report's other numbers are not,
    nor its never (MC 10x10 original); rows without a report number are empty."""
    results = pd.DataFrame(
        constant("sarsa", "4x4", "original", reach=0.9, fall=0.1, stable=300, first=10,
                 end=900)
        + seeds("mc", "10x10", "original", reach=[0.0] * 2, fall=[1.0] * 2, stable=[NAN] * 2,
                first=[NAN] * 2, end=[NAN] * 2, length=[NAN] * 2))
    tables = build_tables(results)
    assert row(tables, "final_path_length")["report_trivial"] is True  # report 6, shortest 6
    for metric in ("ratio_reaching", "ratio_falling", "episodes_to_stable"):
        assert row(tables, metric)["report_trivial"] is False
    never = row(tables, "final_path_length", "mc", "10x10")
    assert never["report_never"] and never["report_trivial"] is False
    for metric in ("first_correct", "episodes_to_correct", "ratio_falling_cut",
                   "first_success", "ratio_timeout"):
        assert row(tables, metric)["report_trivial"] is None
    # without the lake's shortest path the length cannot be called trivial
    plain = build_tables(results.drop(columns="shortest_path_length"))
    assert row(plain, "final_path_length")["report_trivial"] is False
    # read back from tables.csv: True/False, empty where there is no target
    back = pd.read_csv(StringIO(tables_csv(tables)))
    assert back["report_trivial"].isna().sum() == (tables["report_trivial"].isna()).sum()
    assert headline_counts(back) == headline_counts(tables)


def test_falling_plus_cut_where_episodes_are_cut():
    """One seed cut 4% of its episodes: the whole table compares the report's falling (the
    SARSA 4x4 original row's 7.2%) with each seed's falling + cut, by hand; a table where
    nothing is cut compares falling alone; a study with only the old ``ratio_timeout`` reads
    it as the cut share."""
    fall, cut = [0.05, 0.06, 0.07, 0.02], [0.0, 0.0, 0.0, 0.04]
    results = pd.DataFrame(seeds("sarsa", "4x4", "original", reach=[0.95, 0.94, 0.93, 0.94],
                                 fall=fall, cut=cut, stable=[300.0] * 4, first=[9.0] * 4,
                                 end=[800.0] * 4, length=[6.0] * 4))
    tables = build_tables(results)
    both = np.add(fall, cut)
    compared = row(tables, "ratio_falling_cut")
    assert compared["mean"] == pytest.approx(both.mean())
    assert (compared["low"], compared["high"]) == pytest.approx(numpy_interval(both))
    assert compared["report"] == 0.072
    low, high = np.percentile(both, [2.5, 97.5])
    assert compared["report_within_runs"] is bool(low <= 0.072 <= high)
    alone = row(tables, "ratio_falling")
    assert math.isnan(alone["report"]) and alone["report_within_runs"] is None
    assert alone["mean"] == pytest.approx(np.mean(fall))
    block = table_blocks(tables)[0]
    assert [c["metric"] for c in block["cells"][0][1]][1] == "ratio_falling_cut"
    assert block["main"][0][3] == "ratio of falling + cut (ours)"
    assert "ratio of falling + cut" in block["note"] and "reaching + falling = 1" in block["note"]
    assert block["extra"][0][1] == "ratio of falling"  # falling alone among the extras
    # nothing cut: falling alone, and no note
    clean = build_tables(pd.DataFrame(seeds(
        "sarsa", "4x4", "original", reach=[0.95] * 2, fall=[0.05] * 2, stable=[300.0] * 2,
        first=[9.0] * 2, end=[800.0] * 2, length=[6.0] * 2)))
    assert row(clean, "ratio_falling")["report"] == 0.072
    assert math.isnan(row(clean, "ratio_falling_cut")["report"])
    assert "cut" not in table_blocks(clean)[0]["note"]
    # a study made before ratio_cut: ratio_timeout is the cut share
    old = build_tables(results.drop(columns="ratio_cut"))
    assert row(old, "ratio_falling_cut")["mean"] == pytest.approx(both.mean())


def test_not_comparable_and_no_data():
    """The calibration's not-comparable (lake, algorithm) is marked n/c, not ✗, keeps its
    computed marks, and counts as not matched; a study without the stable reading has no data
    there ("no data", not "never") and counts as not matched too."""
    tables = build_tables(study(), calibration=CALIBRATION)
    assert kept_calibration(tables) == table_part(CALIBRATION)
    # kept by reference through pandas' copies of attrs
    assert kept_calibration(tables.copy()) is kept_calibration(tables)
    q = row(tables, "ratio_reaching", "q_learning")
    assert q["report_comparable"] is False and q["report_within_runs"] is True
    assert row(tables, "ratio_reaching")["report_comparable"] is True  # SARSA
    assert row(tables, "first_correct", "q_learning")["report_comparable"] is None
    block = next(b for b in table_blocks(tables) if b["algorithm"] == "q_learning")
    assert {c["mark"] for _, cells in block["cells"] for c in cells if c["compared"]} == \
        {NOT_COMPARABLE_MARK}
    assert "no setting of the grid cuts at most 1% of episodes at 10^4" in block["note"]
    assert f"| {100 * 0.9215:.1f}% n/c | 92.15% |" in tables_markdown(tables)
    # no data: the column is missing
    bare = build_tables(study().drop(columns=["episodes_to_stable"]))
    cell = row(bare, "episodes_to_stable")
    assert cell["has_data"] is False or cell["has_data"] == False  # noqa: E712
    assert cell["report_comparable"] is False and cell["report_within_runs"] is None
    sarsa = next(b for b in table_blocks(bare) if b["algorithm"] == "sarsa")
    stable = sarsa["cells"][0][1][2]
    assert stable["metric"] == "episodes_to_stable" and stable["ours"] == "no data"
    assert stable["mark"] == "" and "No data for episodes to stable reaching" in sarsa["note"]
    # runs made before the readings existed (no stable_window) have no data for all three
    old = build_tables(study().assign(stable_window=NAN))
    assert not row(old, "first_correct")["has_data"]
    assert row(old, "ratio_reaching")["has_data"]


# --------------------------------------------------------------------------- the headline
def test_headline_counts_by_hand():
    """The study's 24 report numbers: 6 trivial lengths (report 6, shortest 6); of the 18
    others, within our single runs: SARSA's 2 original ratios, Q-learning's 6 ratios and its
    2 stable readings at 1000 = 10. Every cell is constant but SARSA reshaped's lengths
    (6, 8, 6), whose interval and runs still hold 6, so the interval count is the same."""
    tables = build_tables(study())
    assert headline_counts(tables) == {"numbers": 24, "trivial": 6, "informative": 18,
                                       "runs": 10, "ci": 10, "not_comparable": 0,
                                       "trivial_runs": 6, "trivial_ci": 6}
    assert numpy_interval([6.0, 8.0, 6.0])[0] == 6.0  # the one cell that is not constant
    assert headline(tables) == (
        "10 of 18 informative report numbers within the middle 95% of our single runs (what "
        "one run, as the report has, could give); 10 of 18 inside our 95% intervals. Apart, "
        "the 6 trivial numbers (an episode length equal to the shortest path, which any "
        "converged policy gives): 6 of 6 within our single runs.")
    # Q-learning not comparable: its 9 informative numbers and 3 trivial ones are not matched
    marked = build_tables(study(), calibration=CALIBRATION)
    assert headline_counts(marked) == {"numbers": 24, "trivial": 6, "informative": 18,
                                       "runs": 2, "ci": 2, "not_comparable": 9,
                                       "trivial_runs": 3, "trivial_ci": 3}
    assert " 9 of the 18 are not comparable with the report and count as not matched." in \
        headline(marked)


def test_headline_context_from_the_calibration():
    text = headline_context(CALIBRATION)
    assert text.startswith("On the calibration sweep (seeds 1000–1003), in-sample and by the "
                           "count before the headline above (reaching and falling apart, the "
                           "episode number as episodes to stable reaching), so not on its "
                           "footing: one grid setting per lake and algorithm drawn at random "
                           "matches 4 of 54 (median; 1 to 9 over 1000 draws), and the best one "
                           "setting per lake and algorithm matches 27 of 54 on the seeds that "
                           "chose it.")
    assert text.endswith("No setting of the grid matches 1 of them: Q-learning on 10x10, "
                         "reshape reward: ratio of reaching.")
    assert headline_context(None) == ""
    assert headline_context({"format": 1}) == ""  # no headline in it
    # the preamble: headline, then the context (kept with the tables or given), then legend
    kept = tables_preamble(build_tables(study(), calibration=CALIBRATION))
    given = tables_preamble(build_tables(study()), CALIBRATION)
    # then the reading's sentences (frozenlab.report.reading), after the legend
    assert kept[1] == given[1] == text
    assert kept[3:] == reading(build_tables(study(), calibration=CALIBRATION), CALIBRATION)
    assert len(kept) > 3
    plain = build_tables(study())  # no calibration: headline, legend, reading
    assert tables_preamble(plain)[2:] == reading(plain) and len(tables_preamble(plain)) > 2


def test_calibration_is_checked():
    assert check_calibration(CALIBRATION) is CALIBRATION
    bad = [({"format": 2}, r"^calibration.format: expected 1, got 2"),
           ([], r"^calibration: expected a dict"),
           ({**CALIBRATION, "headline": {**CALIBRATION["headline"], "ceiling": -1}},
            r"^calibration.headline.ceiling: expected a whole number >= 0"),
           ({**CALIBRATION, "headline": {**CALIBRATION["headline"],
                                         "baseline": {"median": "4", "low": 1, "high": 9,
                                                      "draws": 10}}},
            r"^calibration.headline.baseline.median: expected a finite number"),
           ({**CALIBRATION, "not_comparable": [{"lake": "4x4", "why": "x"}]},
            r"^calibration.not_comparable\[0\].algorithm: expected a non-empty string")]
    for calibration, message in bad:
        with pytest.raises(ValueError, match=message):
            build_tables(study(), calibration=calibration)
    shipped = load_calibration()  # the package may not ship one yet
    assert shipped is None or check_calibration(shipped) is shipped


# --------------------------------------------------------------------------- the reading
def test_reading_on_constructed_tables():
    """Each sentence's numbers worked out from :func:`study`'s docstring."""
    sentences = reading(build_tables(study()))
    assert sentences[0] == (
        "Of the report's 12 ratios, 8 lie within the middle 95% of our single runs and 4 lie "
        "outside: 2 of those within 2 points of our mean, 2 off by 4 points or more, the "
        "largest by 5.0 points (SARSA on 4x4, valid action, ratio of reaching: ours 87.5%, the "
        "report's 92.5%).")
    assert sentences[1] == (
        "The report's 6 episode numbers, read off its training plots, are compared with "
        "episodes to stable reaching (old reading, W=100, q=0.8): 2 of 6 lie within our single "
        "runs.")
    # stable / first: SARSA 300/100 = 3, Q 1000/50 = 20; end / first: 1200/100 = 12 to 30
    assert sentences[2] == (
        "The readings differ on the same runs: in the 6 rows where our seeds have all three, "
        "the mean episodes to stable reaching (old reading, W=100, q=0.8) is 3.0 to 20.0 times "
        "the mean first correct "
        "greedy policy, and the mean correct to the end 12.0 to 30.0 times it.")
    # between first correct and correct to the end: all but SARSA valid (1250 > 1200)
    assert sentences[3] == (
        "The report's episode number lies between our mean first correct greedy policy and our "
        "mean correct to the end in 5 of the 6 rows where it and both means are numbers.")
    assert sentences[4] == (
        "SARSA's 4x4 runs end on 6- and 8-move paths (original: 6 in 3 seeds; reshape "
        "reward: 6 in 2 seeds, 8 in 1 seed; valid action: 6 in 3 seeds).")
    assert sentences[5] == (
        "Q-learning's 4x4 runs end on 6-move paths (original: 6 in 3 seeds; reshape reward: "
        "6 in 3 seeds; valid action: 6 in 3 seeds).")
    assert sentences[6] == (
        "Episodes are cut in 1 of the 6 rows (up to 1.0% of a row's episodes, SARSA on 4x4, "
        "valid action); in their tables the report's ratio of falling is compared with our "
        "falling + cut.")
    assert len(sentences) == 7
    # read back from tables.csv: the same sentences
    assert reading(pd.read_csv(StringIO(tables_csv(build_tables(study()))))) == sentences


def test_reading_with_one_length_and_not_comparable():
    """One length for every method of a lake is one sentence; a not-comparable pair is named
    with its reason, and its ratios are left out of the misses."""
    results = study()
    results.loc[results["final_path_length"] == 8.0, "final_path_length"] = 6.0
    sentences = reading(build_tables(results, calibration=CALIBRATION))
    assert sentences[0].startswith("Of the report's 12 ratios, 2 lie within the middle 95% of "
                                   "our single runs, 6 are not comparable and 4 lie outside: ")
    assert ("On the 4x4 lake every seed of SARSA and Q-learning whose final greedy policy "
            "reaches the goal ends on a 6-move path.") in sentences
    assert sentences[-1] == ("Q-learning on 4x4 is not comparable with the report (no setting "
                             "of the grid cuts at most 1% of episodes at 10^4): its 12 numbers "
                             "count as not matched.")


def test_reading_refuses_bad_input_and_is_empty_without_the_report():
    with pytest.raises(ValueError, match="^tables: expected a pandas DataFrame"):
        reading([1, 2])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^tables: missing the column.s. .*value_counts"):
        reading(build_tables(study()).drop(columns="value_counts"))
    other = study().assign(algorithm="double_q")
    assert reading(build_tables(other)) == []
    assert parse_value_counts("18:17;20:2") == {18.0: 17, 20.0: 2}
    assert parse_value_counts(NAN) == {}
    with pytest.raises(ValueError, match="^value_counts: expected"):
        parse_value_counts("18-17")


def test_the_reading_names_numbers_the_fit_matched_but_unseen_seeds_do_not():
    """The calibration says SARSA's original and reshaped reaching and its original episode
    number were within its single runs on the seeds that chose it; on this study's seeds the
    original reaching is (at the report's number), the reshaped one (1 point off, all seeds
    alike) and the episode number (300 against 1000) are not."""
    def cell(env, **within):
        return {"environment": env, "ours": {k: {"within_runs": v} for k, v in within.items()}}

    calibration = {**CALIBRATION, "not_comparable": [], "choices": [{
        "lake": "4x4", "algorithm": "sarsa", "setting": "s",
        "cells": [cell("original", ratio_reaching=True, episodes_to_stable=True),
                  cell("reshaped", ratio_reaching=True, episodes_to_stable=False),
                  cell("valid", ratio_reaching=False)]}]}
    tables = build_tables(study(), calibration=calibration)
    [sentence] = [s for s in reading(tables) if "which the fit never saw" in s]
    assert sentence.startswith("Of the 3 informative numbers within the chosen settings' single "
                               "runs on the seeds that chose them (the sweep's 1000–1003), 2 "
                               "are not within them on these seeds")
    assert "SARSA on 4x4, reshape reward, ratio of reaching" in sentence
    assert "SARSA on 4x4, original, episodes to stable reaching" in sentence
    assert not any("which the fit never saw" in s for s in reading(build_tables(study())))
