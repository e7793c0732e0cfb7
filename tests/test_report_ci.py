"""The report's numbers against our intervals: ``metrics.within_interval`` (the one rule, shared
with calibrate), the ``report_within_ci`` column of the tables checked against a bootstrap
written out with numpy on constructed results, the report's "never", the headline count, the
marks in tables.md / report.md / report.html, the setting named under a table, and
``best_settings`` on constructed grids whose best setting is known."""

from __future__ import annotations

import math
import re
from io import StringIO

import numpy as np
import pandas as pd
import pytest

from frozenlab.metrics import within_interval
from frozenlab.report.best import BEST_COLUMNS, best_settings, is_grid
from frozenlab.report.html import BEST_TITLE, render_html, render_markdown
from frozenlab.report.reference import ALGORITHMS, ENVIRONMENTS, LAKES, reference_cell
from frozenlab.report.table_data import TABLE_COLUMNS_OUT, build_tables, within_ci_count
from frozenlab.report.tables import (
    INSIDE_MARK,
    OUTSIDE_MARK,
    best_settings_markdown,
    headline,
    table_blocks,
    tables_csv,
    tables_markdown,
)
from independent import numpy_interval

NAN = math.nan
MAIN = ("ratio_reaching", "ratio_falling", "episodes_to_plateau", "final_path_length")
SHORTEST = {"4x4": 6, "10x10": 18}


def runs(algorithm="sarsa", lake="4x4", environment="original", *, reach, fall=None,
         episodes=None, length=None, found=None, setting=None, start=0) -> list[dict]:
    """One row per seed; ``found`` defaults to "has an episode number"; ``episodes`` is both
    the stable reading (compared with the report's episode number) and episodes to correct,
    the first correct greedy policy is a tenth of it."""
    n = len(reach)
    fall = [1 - r for r in reach] if fall is None else fall
    episodes = [100.0] * n if episodes is None else episodes
    length = [6.0] * n if length is None else length
    if found is None:
        found = [e is not None and not (isinstance(e, float) and math.isnan(e))
                 for e in episodes]
    rows = []
    for i in range(n):
        row = {"run_id": f"{algorithm}-{lake}-{environment}-{setting}-{start + i}",
               "algorithm": algorithm, "lake": lake, "environment": environment,
               "seed": start + i, "episodes": 1000, "ratio_reaching": reach[i],
               "ratio_falling": fall[i], "episodes_to_correct": episodes[i],
               "final_path_length": length[i], "found_correct": bool(found[i]),
               "episodes_to_plateau": episodes[i], "first_correct": episodes[i] / 10,
               "stable_window": 100, "stable_level": 0.8, "plateau_window": 100,
               "plateau_level": 0.9,
               "shortest_path_length": SHORTEST.get(lake, 6)}
        if setting is not None:
            row["setting"] = setting
        rows.append(row)
    return rows


def cell(tables, metric, algorithm="sarsa", lake="4x4", environment="original") -> pd.Series:
    rows = tables[(tables["algorithm"] == algorithm) & (tables["lake"] == lake)
                  & (tables["environment"] == environment) & (tables["metric"] == metric)]
    assert len(rows) == 1
    return rows.iloc[0]


# --------------------------------------------------------------------------- the rule
def test_within_interval_numbers_and_never():
    assert within_interval(0.5, 0.4, 0.6)
    assert within_interval(0.4, 0.4, 0.6) and within_interval(0.6, 0.4, 0.6)  # ends inside
    assert not within_interval(0.39, 0.4, 0.6) and not within_interval(0.61, 0.4, 0.6)
    assert within_interval(7.0, 7.0, 7.0)  # every seed agrees
    mean = float(np.mean([0.928] * 5))  # 0.9280000000000002: every seed at the report's 0.928
    assert mean != 0.928 and within_interval(0.928, mean, mean)
    assert not within_interval(0.928 + 1e-9, mean, mean)  # only rounding is forgiven
    for low, high in ((None, 1.0), (0.0, None), (NAN, NAN), (None, None)):
        assert not within_interval(0.5, low, high)  # no interval: no seed has a value
    # never: inside when 0 lies in the share's interval, or no seed has a value
    assert within_interval(None, NAN, NAN, share_low=0.0, count=0)
    assert within_interval(None, NAN, NAN, count=0)
    assert within_interval(None, 100.0, 100.0, share_low=0.0, count=1)
    assert not within_interval(None, 100.0, 200.0, share_low=0.3, count=8)
    assert not within_interval(None, 100.0, 200.0, count=8)  # no share interval given
    assert not within_interval(None, 100.0, 200.0, share_low=NAN, count=8)


def test_intervals_are_numpys_draw_for_draw():
    """``bootstrap_ci`` keeps the resampled rows of each seed and sample size (every cell with
    as many seeds draws the same): the intervals are still numpy's, for sizes seen before or
    not, NaNs dropped; ``bootstrap_band`` the same with a seed of any integer type. (Up to the
    last bits: the package's tails are ``(1 - 0.95) / 2``, not 0.025; another draw would move
    the ends by about 1e-3.)"""
    from frozenlab.metrics import bootstrap_band, bootstrap_ci
    from independent import numpy_interval

    rng = np.random.default_rng(11)
    for size in (20, 7, 20, 2, 7, 20, 3):
        x = rng.normal(size=size)
        x[rng.random(size) < 0.2] = np.nan
        assert bootstrap_ci(x)[1:] == pytest.approx(numpy_interval(x), rel=0, abs=1e-12)
        assert bootstrap_ci(x) == bootstrap_ci(x.copy())  # again, from the kept rows
    curves = rng.random((6, 40))
    rows = np.random.default_rng(3).integers(0, 6, size=(400, 6))
    expected = np.quantile(curves[rows].mean(axis=1), [0.025, 0.975], axis=0)
    for seed in (3, np.int64(3), np.uint8(3)):
        _mean, lo, hi = bootstrap_band(curves, seed=seed)
        assert np.stack([lo, hi]) == pytest.approx(expected, rel=0, abs=1e-12)


def test_within_interval_refuses_bad_input():
    with pytest.raises(ValueError, match="^value: .*None for never"):
        within_interval(NAN, 0.0, 1.0)
    with pytest.raises(ValueError, match="^low, high: expected low <= high"):
        within_interval(0.5, 0.6, 0.4)
    with pytest.raises(ValueError, match="^count: "):
        within_interval(None, 0.0, 1.0, share_low=0.0, count=-1)


# --------------------------------------------------------------------------- the column
def test_clear_cut_cells():
    """Every seed equal: the interval is that value; the report's sarsa 4x4 original row is
    [0.928, 0.072, 1000, 6]."""
    results = pd.DataFrame(runs(reach=[0.928] * 5, fall=[0.5] * 5, episodes=[1000.0] * 5,
                                length=[8.0] * 5))
    tables = build_tables(results)
    assert list(tables.columns) == list(TABLE_COLUMNS_OUT)
    assert cell(tables, "ratio_reaching")["report_within_ci"] is True
    assert cell(tables, "ratio_falling")["report_within_ci"] is False   # 0.072 vs 0.5
    assert cell(tables, "episodes_to_plateau")["report_within_ci"] is True
    assert cell(tables, "final_path_length")["report_within_ci"] is False  # 6 vs 8
    for metric in ("ratio_timeout", "first_success", "episodes_to_optimal", "first_correct",
                   "episodes_to_correct", "ratio_falling_cut",
                   "success_probability", "found_correct"):
        assert cell(tables, metric)["report_within_ci"] is None  # the report has no number
    assert not tables["report_never"].any()
    assert within_ci_count(tables) == (2, 4)


def test_marks_against_numpy_bootstrap():
    """Random seeds around the report's numbers: each mark is (lo <= report <= hi) with the
    interval computed here; both answers occur."""
    gen = np.random.default_rng(11)
    ref = reference_cell("q_learning", "10x10", "original")
    seen = {True: 0, False: 0}
    for trial in range(25):
        n = int(gen.integers(3, 15))
        spread = gen.uniform(0.005, 0.08)
        reach = np.clip(ref["ratio_reaching"] + gen.normal(gen.uniform(-0.05, 0.05), spread, n),
                        0, 1)
        fall = np.clip(1 - reach + gen.normal(0, 0.01, n), 0, 1)
        episodes = np.round(ref["episodes_to_plateau"] * gen.lognormal(0, 0.4, n))
        found = gen.random(n) < 0.8
        found[0] = True
        length = gen.integers(18, 21, n).astype(float)
        results = pd.DataFrame(runs(
            "q_learning", "10x10", "original", reach=reach.tolist(), fall=fall.tolist(),
            episodes=[float(e) if f else NAN for e, f in zip(episodes, found, strict=True)],
            length=[float(v) if f else NAN for v, f in zip(length, found, strict=True)]))
        tables = build_tables(results)
        for metric, x in (("ratio_reaching", reach), ("ratio_falling", fall),
                          ("episodes_to_plateau", np.where(found, episodes, NAN)),
                          ("final_path_length", np.where(found, length, NAN))):
            lo, hi = numpy_interval(x)
            row = cell(tables, metric, "q_learning", "10x10", "original")
            assert row["low"] == pytest.approx(lo, rel=1e-12)
            assert row["high"] == pytest.approx(hi, rel=1e-12)
            expected = bool(lo <= ref[metric] <= hi)
            assert row["report_within_ci"] is expected, (trial, metric, lo, hi, ref[metric])
            seen[expected] += 1
    assert seen[True] > 5 and seen[False] > 5


def test_episode_columns_only_over_seeds_that_found_a_correct_policy():
    """A seed without a correct policy at the end has no episodes to correct or length,
    whatever its row says: here its 5 and 3 would pull the interval off 1000 and the report's
    6. The stable reading is behavioural, not gated: its 5s count."""
    results = pd.DataFrame(runs(reach=[0.9] * 6, episodes=[1000.0] * 4 + [5.0, 5.0],
                                length=[6.0] * 4 + [3.0, 3.0],
                                found=[True] * 4 + [False, False]))
    tables = build_tables(results)
    for metric in ("episodes_to_correct", "final_path_length"):
        row = cell(tables, metric)
        assert (row["n"], row["of"]) == (4, 6)
        assert row["low"] == row["high"] == row["mean"]
    assert cell(tables, "final_path_length")["report_within_ci"] is True
    assert cell(tables, "episodes_to_correct")["report_within_ci"] is None  # shown beside
    stable = cell(tables, "episodes_to_plateau")
    assert (stable["n"], stable["of"]) == (6, 6)
    assert stable["mean"] == pytest.approx((4 * 1000 + 2 * 5) / 6)


def test_the_reports_never():
    """Monte Carlo on the original 10x10 lake: the report says None (never) for its episode
    number and length. Inside when 0 lies in the bootstrap interval of the share of seeds that
    have one."""
    def never_marks(found: list[bool]) -> tuple[bool, bool]:
        k = len(found)
        results = pd.DataFrame(runs(
            "mc", "10x10", "original", reach=[0.0] * k, fall=[1.0] * k,
            episodes=[40_000.0 if f else NAN for f in found],
            length=[18.0 if f else NAN for f in found]))
        tables = build_tables(results)
        rows = [cell(tables, m, "mc", "10x10", "original")
                for m in ("episodes_to_plateau", "final_path_length")]
        assert all(r["report_never"] is True or r["report_never"] == True for r in rows)  # noqa: E712
        assert all(math.isnan(r["report"]) for r in rows)
        return rows[0]["report_within_ci"], rows[1]["report_within_ci"]

    assert never_marks([False] * 20) == (True, True)   # never, and no seed found one
    assert never_marks([True] * 20) == (False, False)  # every seed found one
    one = [True] + [False] * 19
    lo, _ = numpy_interval(np.array(one, dtype=float))
    assert lo == 0.0 and never_marks(one) == (True, True)  # 1 of 20: 0 in the interval
    half = [True, False] * 10
    lo, _ = numpy_interval(np.array(half, dtype=float))
    assert lo > 0 and never_marks(half) == (False, False)
    # the ratios of that row are numbers (0% and 100%), not never
    results = pd.DataFrame(runs("mc", "10x10", "original", reach=[0.0] * 3, fall=[1.0] * 3))
    tables = build_tables(results)
    assert cell(tables, "ratio_reaching", "mc", "10x10", "original")["report_never"] == False  # noqa: E712,E501
    assert cell(tables, "ratio_reaching", "mc", "10x10", "original")["report_within_ci"] is True


def test_tables_not_in_the_report_have_no_marks():
    results = pd.DataFrame(runs("double_q", reach=[0.5, 0.6]) + runs("sarsa", "4x4", "slippery",
                                                                      reach=[0.5, 0.6]))
    tables = build_tables(results)
    assert tables["report_within_ci"].isna().all()
    assert not tables["report_never"].any()
    assert within_ci_count(tables) == (0, 0)
    assert headline(tables).startswith("No report numbers to compare with")
    text = tables_markdown(tables)
    assert INSIDE_MARK not in text and OUTSIDE_MARK not in text
    assert "| — |" in text  # no report number, not the report's None


def test_tables_and_calibrate_agree():
    """The tables and calibrate mark the report's numbers by the same rule: on a one-setting
    study at random around the report's numbers, the same marks of the ratios and lengths
    (the episode number: the tables compare the stable reading, calibrate its own)."""
    from frozenlab.calibrate import calibrate, shipped_target

    gen = np.random.default_rng(5)
    rows = []
    for algorithm in ALGORITHMS:
        for lake in LAKES:
            for env in ENVIRONMENTS:
                ref = reference_cell(algorithm, lake, env)
                n = 8
                found = gen.random(n) < (0.1 if math.isnan(ref["episodes_to_plateau"]) else 0.8)
                base = 1000.0 if math.isnan(ref["episodes_to_plateau"]) else \
                    ref["episodes_to_plateau"]
                reach = np.clip(ref["ratio_reaching"] + gen.normal(0, 0.03, n), 0, 1)
                rows += runs(algorithm, lake, env, reach=reach.tolist(),
                             fall=np.clip(1 - reach + gen.normal(0, 0.02, n), 0, 1).tolist(),
                             episodes=np.where(found, np.round(base * gen.lognormal(0, 0.3, n)),
                                               NAN).tolist(),
                             length=np.where(found, gen.integers(6, 20, n), NAN).tolist(),
                             setting="s")
    results = pd.DataFrame(rows)
    tables = build_tables(results)
    marks = {}
    for choice in calibrate(results, shipped_target()).choices:
        for c in choice.cells:
            for metric, ok in c["inside"].items():
                marks[(choice.algorithm, choice.lake, c["environment"], metric)] = ok
    assert len(marks) == 72
    ours = {(r["algorithm"], r["lake"], r["environment"], r["metric"]): r["report_within_ci"]
            for r in tables.to_dict("records") if r["metric"] in MAIN[:2] + MAIN[3:]}
    assert len(ours) == 54
    assert ours == {k: v for k, v in marks.items() if k in ours}
    assert 0 < sum(marks.values()) < 72


# --------------------------------------------------------------------------- the count
def full_study(seeds: int = 3) -> pd.DataFrame:
    """Every row of the report's Tables 1-6, each seed at the report's own numbers (so every
    number is inside) except the ratio of falling of the 4x4 tables, moved off by 0.2."""
    rows = []
    for algorithm in ALGORITHMS:
        for lake in LAKES:
            for env in ENVIRONMENTS:
                ref = reference_cell(algorithm, lake, env)
                fall = ref["ratio_falling"] + (0.2 if lake == "4x4" else 0.0)
                rows += runs(algorithm, lake, env, reach=[ref["ratio_reaching"]] * seeds,
                             fall=[fall] * seeds,
                             episodes=[ref["episodes_to_plateau"]] * seeds,
                             length=[ref["final_path_length"]] * seeds)
    return pd.DataFrame(rows)


def test_headline_count_on_the_full_study_and_read_back_from_csv():
    tables = build_tables(full_study())
    assert within_ci_count(tables) == (72 - 9, 72)  # 18 rows x 4 numbers; 9 rows on 4x4
    # 17 lengths at the shortest path are trivial (MC 10x10 original says never): 55 others,
    # 9 of them (the 4x4 falls) off
    assert headline(tables) == (
        "46 of 55 informative report numbers within the middle 95% of our single runs (what "
        "one run, as the report has, could give); 46 of 55 inside our 95% intervals. Apart, "
        "the 17 trivial numbers (an episode length equal to the shortest path, which any "
        "converged policy gives): 17 of 17 within our single runs.")
    assert within_ci_count(tables, "report_within_runs") == (63, 72)  # every seed alike
    back = pd.read_csv(StringIO(tables_csv(tables)))
    assert list(back.columns) == list(TABLE_COLUMNS_OUT)
    assert within_ci_count(back) == (63, 72)
    assert back["report_never"].sum() == 2  # MC 10x10 original: episode number and length


def test_headline_count_on_a_constructed_table():
    tables = pd.DataFrame({"report_within_ci": [True, False, None, True, NAN, np.True_,
                                                "False", "True"]})
    assert within_ci_count(tables) == (4, 6)
    with pytest.raises(ValueError, match="^tables: missing the column report_within_ci"):
        within_ci_count(pd.DataFrame({"mean": [1.0]}))
    with pytest.raises(ValueError, match="^tables: expected a pandas DataFrame"):
        within_ci_count([True, False])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^report_within_ci: expected True, False or empty"):
        within_ci_count(pd.DataFrame({"report_within_ci": ["maybe"]}))


def test_build_tables_refuses_bad_input():
    with pytest.raises(ValueError, match="^results: expected a pandas DataFrame"):
        build_tables({"algorithm": ["sarsa"]})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^results: missing the column.s. environment"):
        build_tables(pd.DataFrame({"algorithm": ["sarsa"], "lake": ["4x4"]}))


# --------------------------------------------------------------------------- the marks
def test_marks_in_tables_md_report_md_and_report_html():
    tables = build_tables(full_study())
    inside, total = within_ci_count(tables)
    text = tables_markdown(tables)
    first = headline(tables)
    assert text.startswith(first + "\n")
    # the marks are the single-runs count (here equal to the intervals': every seed alike)
    assert within_ci_count(tables, "report_within_runs") == (inside, total)
    assert text.count(INSIDE_MARK) == inside + 1 and text.count(OUTSIDE_MARK) == total - inside + 1
    # Table 3 (SARSA 4x4): the ratio of falling is 0.2 off (outside); the report's 7.2% kept
    original = next(line for line in text.split("### Table 3")[1].splitlines()
                    if line.startswith("| original |"))
    cells = [c.strip() for c in original.strip("|").split("|")]
    assert cells[1].endswith(INSIDE_MARK) and cells[2] == "92.8%"
    assert cells[3].endswith(OUTSIDE_MARK) and cells[4] == "7.2%"
    assert "| None |" in text.split("### Table 2")[1].split("### Table 3")[0]

    md = render_markdown(title="t", intro=[], tables=tables, claims=[], figures=[])
    after = md.split("## Tables\n", 1)[1].lstrip("\n").splitlines()
    assert after[0] == f"**{first}**"
    assert INSIDE_MARK in after[2] and OUTSIDE_MARK in after[2]  # the legend
    assert BEST_TITLE not in md

    html = render_html(title="t", intro=[], tables=tables, claims=[], figures=[])
    section = html.split('<h2 id="tables">Tables</h2>', 1)[1]
    assert section.lstrip().startswith(f'<p class="headline"><b>{first}</b></p>')
    assert len(re.findall(r'<td class="inside">', html)) == inside
    assert len(re.findall(r'<td class="outside">', html)) == total - inside
    # ours and the report's number share one cell: 1 + 4 columns per row of a main table (the
    # report's four; the three readings of the episode number have a table of their own)
    mains = re.findall(r'<table class="main">(.*?)</table>', html)
    assert len(mains) == 6
    for table in mains:
        for row in re.findall(r"<tr>(.*?)</tr>", table.split("<tbody>")[1]):
            tds = re.findall(r"<td[^>]*>(.*?)</td>", row)
            assert len(tds) == 5
            assert all('<span class="ref">report ' in td for td in tds[1:])


def test_setting_named_under_the_title():
    def notes(results) -> list[str]:
        return [b["note"] for b in table_blocks(build_tables(pd.DataFrame(results)))]

    assert notes(runs(reach=[0.5, 0.6], setting="alpha=0.1,gamma=0.9")) == \
        ["Setting: alpha=0.1,gamma=0.9."]
    assert notes(runs(reach=[0.5, 0.6], setting="default")) == [""]
    assert notes(runs(reach=[0.5, 0.6])) == [""]  # no setting column
    pooled = notes(runs(reach=[0.5], setting="a") + runs(reach=[0.6], setting="b", start=1))
    assert pooled[0].startswith("Each row pools the runs of several settings (up to 2)")
    tables = build_tables(pd.DataFrame(runs(reach=[0.5, 0.6], setting="alpha=0.1")))
    assert "### Table 3: SARSA on the 4x4 lake (2 seeds)\n\nSetting: alpha=0.1.\n" in \
        tables_markdown(tables)
    assert '<p class="note">Setting: alpha=0.1.</p>' in render_html(
        title="t", intro=[], tables=tables, claims=[], figures=[])


# --------------------------------------------------------------------------- best settings
def grid_results() -> pd.DataFrame:
    """Settings in grid order a, b, c, d per (lake, environment, algorithm):

    - sarsa 4x4 original: b has the most seeds with a correct policy (4 of 4);
    - sarsa 4x4 reshaped: a and c tie on that (2 of 4), c reaches more often;
    - mc 4x4 original: b and c tie on both, c needs fewer episodes; a found none;
    - q_learning 10x10 original: all alike, so the first in grid order (a).
    """
    rows = []
    f2 = [True, True, False, False]

    def add(alg, lake, env, setting, reach, episodes, found):
        rows.extend(runs(alg, lake, env, reach=reach, found=found, setting=setting,
                         episodes=[e if f else NAN for e, f in zip(episodes, found, strict=True)]))

    add("sarsa", "4x4", "original", "a", [0.9] * 4, [100.0] * 4, f2)
    add("sarsa", "4x4", "original", "b", [0.5, 0.6, 0.55, 0.7], [300.0, 350, 400, 500],
        [True] * 4)
    add("sarsa", "4x4", "original", "c", [0.95] * 4, [50.0] * 4, [True, False, False, False])
    add("sarsa", "4x4", "reshaped", "a", [0.6] * 4, [100.0] * 4, f2)
    add("sarsa", "4x4", "reshaped", "b", [0.9] * 4, [100.0] * 4, [False] * 4)
    add("sarsa", "4x4", "reshaped", "c", [0.7, 0.8, 0.7, 0.8], [100.0] * 4, f2)
    add("mc", "4x4", "original", "a", [0.99] * 4, [1.0] * 4, [False] * 4)
    add("mc", "4x4", "original", "b", [0.5] * 4, [900.0] * 4, [True] * 4)
    add("mc", "4x4", "original", "c", [0.5] * 4, [300.0, 500.0, 400.0, 600.0], [True] * 4)
    for s in ("a", "b", "c", "d"):
        add("q_learning", "10x10", "original", s, [0.3] * 4, [2000.0] * 4, [True] * 4)
    return pd.DataFrame(rows)


def test_best_settings_on_a_constructed_grid():
    results = grid_results()
    best = best_settings(results.sample(frac=1.0, random_state=3)  # the grid order: a, b, c, d
                         .sort_values("setting", kind="stable"))
    assert list(best.columns) == list(BEST_COLUMNS)
    # the report's lakes, environments and algorithms first, in its order
    keys = list(zip(best["lake"], best["environment"], best["algorithm"], strict=True))
    assert keys == [("4x4", "original", "mc"), ("4x4", "original", "sarsa"),
                    ("4x4", "reshaped", "sarsa"), ("10x10", "original", "q_learning")]
    chosen = dict(zip(keys, best["setting"], strict=True))
    assert chosen == {("4x4", "original", "mc"): "c", ("4x4", "original", "sarsa"): "b",
                      ("4x4", "reshaped", "sarsa"): "c", ("10x10", "original", "q_learning"): "a"}
    assert best["settings"].tolist() == [3, 3, 3, 4]
    assert best["seeds"].tolist() == [4, 4, 4, 4]
    row = best.iloc[1]  # sarsa 4x4 original, setting b
    reach = np.array([0.5, 0.6, 0.55, 0.7])
    assert row["ratio_reaching_mean"] == pytest.approx(reach.mean())
    lo, hi = numpy_interval(reach)
    assert (row["ratio_reaching_low"], row["ratio_reaching_high"]) == \
        (pytest.approx(lo, rel=1e-12), pytest.approx(hi, rel=1e-12))
    lo, hi = numpy_interval([300.0, 350, 400, 500])
    assert row["episodes_to_correct_mean"] == pytest.approx(387.5)
    assert (row["episodes_to_correct_low"], row["episodes_to_correct_high"]) == \
        (pytest.approx(lo, rel=1e-12), pytest.approx(hi, rel=1e-12))
    assert row["found_correct_mean"] == row["found_correct_low"] == row["found_correct_high"] == 1
    shares = best.iloc[2]  # sarsa 4x4 reshaped, setting c: 2 of 4 found one
    lo, hi = numpy_interval([1.0, 1.0, 0.0, 0.0])
    assert shares["found_correct_mean"] == 0.5 and shares["episodes_to_correct_n"] == 2
    assert (shares["found_correct_low"], shares["found_correct_high"]) == \
        (pytest.approx(lo), pytest.approx(hi))
    # grid order is the order settings first appear: reversed, the last tie-breaker flips
    reversed_order = best_settings(results.iloc[::-1])
    last = reversed_order[reversed_order["algorithm"] == "q_learning"].iloc[0]
    assert last["setting"] == "d"


def test_best_settings_markdown_and_report_section():
    best = best_settings(grid_results())
    text = best_settings_markdown(best)
    lines = text.splitlines()
    assert lines[0].startswith("The best setting of each lake, environment and algorithm")
    assert lines[2] == ("| lake | environment | algorithm | best setting | settings compared | "
                        "seeds with a correct policy | ratio of reaching | episodes to a correct "
                        "policy |")
    assert len(lines) == 4 + len(best)
    sarsa = next(line for line in lines if "| SARSA | b |" in line)
    assert "| 100.0% (4/4) |" in sarsa and "(4/4 seeds)" in sarsa
    tables = build_tables(grid_results())
    md = render_markdown(title="t", intro=[], tables=tables, claims=[], figures=[], best=best)
    assert f"## {BEST_TITLE}\n" in md
    assert md.index("## Tables") < md.index(f"## {BEST_TITLE}") < md.index("## Figures")
    assert "## The report's claims" not in md  # no claims given: no section
    assert "Each row pools the runs of several settings (up to 4)" in md
    html = render_html(title="t", intro=[], tables=tables, claims=[], figures=[], best=best)
    assert 'id="best-setting-per-lake--environment-and-algorithm"' in html
    assert html.count('<td class="setting">') == len(best)
    with pytest.raises(ValueError, match="^best: missing the column"):
        render_markdown(title="t", intro=[], tables=tables, claims=[], figures=[],
                        best=best.drop(columns="settings"))
    with pytest.raises(ValueError, match="^best: expected a pandas DataFrame"):
        best_settings_markdown([1, 2])  # type: ignore[arg-type]


def test_is_grid():
    assert is_grid(grid_results())
    one_each = pd.DataFrame(runs(reach=[0.5], setting="a") + runs("mc", reach=[0.5], setting="b"))
    assert not is_grid(one_each)  # one setting per (lake, algorithm)
    assert not is_grid(pd.DataFrame(runs(reach=[0.5, 0.6])))  # no setting column
    with pytest.raises(ValueError, match="^results: expected a pandas DataFrame"):
        is_grid(None)  # type: ignore[arg-type]


def test_best_settings_refuses_bad_input():
    results = grid_results()
    with pytest.raises(ValueError, match="^results: expected a pandas DataFrame"):
        best_settings(results.to_dict("records"))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^results: missing the column.s. setting"):
        best_settings(results.drop(columns="setting"))
    with pytest.raises(ValueError, match="^results: no runs to compare"):
        best_settings(results.iloc[:0])


def test_within_runs_against_numpy_percentiles():
    """The report's number against the middle 95% of our single runs: numpy's 2.5th and
    97.5th percentiles of the seeds' values; its never against our seeds that never found
    one."""
    reach = [0.60, 0.62, 0.70, 0.71, 0.73, 0.80, 0.85, 0.90]  # SARSA 4x4 original: report 92.8%
    episodes = [400, 500, 900, 1100, 1300, 1500, 2500, NAN]
    tables = build_tables(pd.DataFrame(runs("sarsa", "4x4", "original", reach=reach,
                                            episodes=episodes)))
    cell = tables.set_index("metric")
    lo, hi = np.percentile(reach, [2.5, 97.5])
    assert hi < 0.928 and not cell.loc["ratio_reaching", "report_within_runs"]
    assert not cell.loc["ratio_reaching", "report_within_ci"]
    finite = [e for e in episodes if not math.isnan(e)]
    lo, hi = np.percentile(finite, [2.5, 97.5])
    assert lo <= 1000 <= hi and cell.loc["episodes_to_plateau", "report_within_runs"]
    # the report's never (MC 10x10 original): one of our 8 seeds never found one either
    mc = build_tables(pd.DataFrame(runs("mc", "10x10", "original", reach=[0.0] * 8,
                                        episodes=episodes))).set_index("metric")
    assert mc.loc["episodes_to_plateau", "report_never"]
    assert mc.loc["episodes_to_plateau", "report_within_runs"]
    every = build_tables(pd.DataFrame(runs("mc", "10x10", "original", reach=[0.0] * 8,
                                           episodes=finite + [700]))).set_index("metric")
    assert every.loc["episodes_to_plateau", "report_within_runs"] is False
    # the other metrics have no report number, so no mark
    assert cell.loc["first_success", "report_within_runs"] is None
