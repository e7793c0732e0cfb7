"""The training lengths the report's digits allow (frozenlab.calibration.digits): on tables
made here from known runs, printed by truncation or rounding, with trailing zeros stripped and
with cut episodes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frozenlab.calibration.digits import k_range, row_likelihood, shown, training_lengths
from frozenlab.calibration_target import parse_target


def printed(k: int, n: int, decimals: int, rule: str) -> float:
    """k / n as the report prints it: a percentage to ``decimals`` decimals by ``rule``, its
    trailing zeros stripped (the float carries only the digits shown)."""
    scaled = 100 * 10 ** decimals * k
    v = scaled // n if rule == "truncation" else (2 * scaled + n) // (2 * n)
    return float(f"{v / 10 ** decimals:.{decimals}f}") / 100


def table(rows: list[tuple[int, int]], n: int, rule: str, decimals: int = 2,
          episode: int = 400, algorithm: str = "sarsa"):
    """A target whose rows are runs of ``n`` episodes reaching k_reach and falling k_fall."""
    envs = {}
    for i, (reach, fall) in enumerate(rows):
        envs[f"env{i}"] = [printed(reach, n, decimals, rule), printed(fall, n, decimals, rule),
                           episode, 6]
    return parse_target({"tables": {algorithm: {"4x4": envs}}}, strict=False)


def test_shown_and_the_k_ranges_by_hand():
    assert shown(0.83518) == (83518, 3) and shown(0.856) == (856, 1) and shown(1.0) == (100, 0)
    n = np.array([2000, 3000])
    # 87.85% of 2000 is k = 1757 exactly; of 3000 no k truncates to 87.85 (2635 → 87.833)
    low, high = k_range(8785, 2, n, "truncation")
    assert (low[0], high[0]) == (1757, 1757) and low[1] > high[1]
    # 87.87 by rounding: 2636 / 3000 = 87.8667%
    low, high = k_range(8787, 2, n, "rounding")
    assert low[1] == high[1] == 2636


@pytest.mark.parametrize("rule", ["truncation", "rounding"])
def test_a_table_printed_from_known_runs_gives_back_its_length_and_rule(rule):
    n = 1700
    rng = np.random.default_rng(4)
    reach = rng.integers(1100, 1650, size=5)
    rows = [(int(k), n - int(k)) for k in reach]
    found = training_lengths(table(rows, n, rule))
    assert found["rule"] == rule and found["log10_rule_bayes_factor"] > 1
    (lake,) = found["lengths"]
    assert lake["best"] == n and lake["cut_rows"] == []
    assert lake["log10_bf_runner_up"] > 0


def test_stripped_zeros_still_give_the_length():
    # 1700 of 2000 = 85% exactly, printed "85%"; the other rows pin N = 2000
    rows = [(1700, 300), (1757, 243), (1869, 131), (1843, 157)]
    target = table(rows, 2000, "truncation")
    assert target.tables["sarsa"]["4x4"]["env0"]["ratio_reaching"] == 0.85
    (lake,) = training_lengths(target)["lengths"]
    assert lake["best"] == 2000


def test_a_row_that_needs_cut_episodes_is_named():
    # 1000 episodes: 500 reach, 480 fall, 20 cut: printed 50% and 48%, which no k_cut = 0 gives
    rows = [(500, 480), (901, 99), (733, 267)]
    target = table(rows, 1000, "truncation", decimals=1)
    like, cut = row_likelihood(0.5, 0.48, np.array([1000]), "truncation")
    # at the shown decimals, "50%" is 500-509 and "48%" 480-489 of 1000: at least
    # 1000 - 509 - 489 = 2 cut
    assert cut[0] == 2 and like[0] > 0
    (lake,) = training_lengths(target, lengths=np.array([1000, 1100]))["lengths"]
    assert lake["best"] == 1000 and lake["cut_rows"] == ["sarsa env0"]


def test_the_episode_numbers_bound_the_length_and_the_fit_is_compared():
    rows = [(1757, 243), (1869, 131), (1843, 157)]
    target = table(rows, 2000, "truncation", episode=2500)
    (lake,) = training_lengths(target, fitted={("4x4", "td"): 3000})["lengths"]
    assert lake["bound"] == 2500 and lake["best"] >= 2500  # 2000 itself is ruled out
    assert lake["fitted"] == 3000
    (free,) = training_lengths(table(rows, 2000, "truncation"),
                               fitted={("4x4", "td"): 3000})["lengths"]
    assert free["best"] == 2000
    # 3000 cannot print 87.85% without cuts: far less likely
    assert free["log10_bf_fitted"] is None or free["log10_bf_fitted"] > 2
    assert not math.isnan(free["log10_bf_runner_up"])


def test_the_report_section_shows_the_lengths_beside_the_studys():
    import pandas as pd

    from frozenlab.report.digits_section import digits_section

    rows = [(1757, 243), (1869, 131), (1843, 157)]
    target = table(rows, 2000, "truncation")
    results = pd.DataFrame([{"algorithm": "sarsa", "lake": "4x4", "environment": "env0",
                             "seed": s, "episodes": 3000} for s in range(3)])
    section = digits_section(results, target)
    assert section is not None and section.key == "digits"
    (row,) = section.blocks[-1].rows
    assert row[:3] == ["4x4", "SARSA and Q-learning", "2,000"]
    assert row[5].startswith("3,000 (")  # this study's N, and how much less likely it is
    # exact shares print alike under both rules: the rule is the data's, whichever it is
    assert section.data["rule"] in ("truncation", "rounding")
    assert digits_section(results, None) is None
