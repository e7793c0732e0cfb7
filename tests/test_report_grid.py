"""The report of a grid study: Tables 1-6, the per-run figures and the claims show one setting
per (lake, algorithm), the one `frozenlab calibrate` picks against the report's tables; the best
settings, the sensitivity figures and the claims across settings use every setting."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from frozenlab.calibrate import calibrate, shipped_target
from frozenlab.report import choose_settings, make_report
from frozenlab.study.store import load_results
from helpers import finished_study

STUDY = """\
    target = "report"
    seeds = 3
    algorithms = ["mc", "sarsa", "q_learning"]
    max_steps = "none"
    step_cap = 500
    [[lakes]]
    map = "4x4"
    episodes = 300
    [[lakes]]
    map = ["SFFF", "FFFF", "FHFF", "FFFG"]
    name = "mine"
    episodes = 200
    [environments]
    original = {}
    reshaped = { rewards = "reshaped" }
    valid = { actions = "valid" }
    [hyperparameters.default]
    epsilon = ["0.05", "linear:1:0.01:150"]
    alpha = ["0.1", "0.3"]
"""


def best_by_pandas(results: pd.DataFrame, lake: str, alg: str) -> str:
    """The best-setting rule computed here with pandas: the most seeds correct, then the
    highest ratio of reaching, then the fewest episodes to a correct policy (over the seeds
    that found one), then grid order."""
    part = results[(results["lake"] == lake) & (results["algorithm"] == alg)]
    found = part["found_correct"].astype(bool)
    score = part.assign(found=found.astype(float),
                        episodes=part["episodes_to_correct"].where(found)).groupby(
        "setting", sort=False)[["found", "ratio_reaching", "episodes"]].mean()
    return str(score.sort_values(["found", "ratio_reaching", "episodes"],
                                 ascending=[False, False, True], na_position="last",
                                 kind="stable").index[0])


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = finished_study(tmp_path_factory.mktemp("grid-report"), STUDY)
    return out, make_report(out, workers=1)


def test_the_tables_show_the_calibrated_setting_of_each_lake_and_algorithm(built):
    out, build = built
    results = load_results(out)
    chosen = choose_settings(results)
    # on the report's lake, the calibration's choice
    picked = {(c.lake, c.algorithm): c.setting
              for c in calibrate(results, shipped_target()).choices}
    assert {k: v for k, v in chosen.items() if k[0] == "4x4"} == picked
    # on a lake the report lacks: the most seeds correct, then the highest ratio of reaching,
    # then the fewest episodes to a correct policy (over the seeds that found one), then grid
    # order
    for alg in ("mc", "sarsa", "q_learning"):
        assert chosen["mine", alg] == best_by_pandas(results, "mine", alg)
    tables = build.tables
    assert tables is not None
    for (lake, alg), setting in chosen.items():
        rows = tables[(tables["lake"] == lake) & (tables["algorithm"] == alg)]
        assert set(rows["setting"]) == {setting} and set(rows["settings"]) == {1}
        cell = results[(results["lake"] == lake) & (results["algorithm"] == alg)
                       & (results["environment"] == "original") & (results["setting"] == setting)]
        mean = rows[(rows["environment"] == "original")
                    & (rows["metric"] == "ratio_reaching")]["mean"].iloc[0]
        assert mean == pytest.approx(cell["ratio_reaching"].mean())
    csv = pd.read_csv(build.tables_csv)
    assert csv["report_within_ci"].notna().sum() == 3 * 3 * 4  # Tables 1-3: 9 cells × 4 numbers


def test_the_grid_sections_use_every_setting(built):
    out, build = built
    names = {p.name for p in build.figures}
    for lake in ("4x4", "mine"):
        for env in ("original", "reshaped", "valid"):
            assert f"sensitivity_{lake}_{env}.png" in names
            assert f"heatmap_{lake}_{env}.png" in names
    # one Figure 11 per cell of the chosen settings, not one per setting
    assert sum(n.startswith("fig11_") for n in names) == 2 * 3 * 3
    md = build.markdown.read_text()
    assert "Best setting per lake, environment and algorithm" in md
    assert "216 finished runs from" in md and "A grid study: 4 settings per lake and " in md
    assert "one setting (54 of the 216 runs), the one closest to the target's tables" in md
    assert "informative report numbers lie within the middle 95% of our single runs" in md
    assert "if the report's numbers were single runs of our settings" in md
    claims = json.loads(build.claims_json.read_text())
    across = {c["number"]: c["across_settings"] for c in claims}
    assert across[1]["settings"] == 4  # the 4 grid points all three algorithms share, on 4x4
    # per lake, algorithm and setting: 2 * 3 * 4 units, each "no data" with this grid's few
    # seeds (claim 4 asks for significance after Holm's correction, out of reach of 3 seeds)
    assert across[4]["settings"] + across[4]["no_data"] == 2 * 3 * 4
    assert 0 <= across[1]["holds"] <= 4 and across[1]["robustness"] in (
        "robust", "fragile", "reversed", "does not hold")
    html = build.html.read_text()
    assert "Sensitivity to the hyperparameters" in html and "Best setting per lake" in html


def test_a_study_with_one_setting_each_chooses_nothing():
    frame = pd.DataFrame({"lake": ["4x4"] * 2, "algorithm": ["mc", "sarsa"],
                          "setting": ["default", "default"], "found_correct": [True, False],
                          "ratio_reaching": [0.5, 0.4]})
    assert choose_settings(frame) == {}
    assert choose_settings(frame.drop(columns="setting")) == {}


def test_every_setting_is_in_the_report_and_in_tables_csv(built):
    """The table of every setting: one row per (lake, environment, algorithm, setting) in the
    report, sortable in HTML; in tables.csv the shown settings' rows and one row per other
    setting and metric, whose means are the seeds' means computed here with pandas."""
    out, build = built
    results = load_results(out)
    md = build.markdown.read_text()
    section = md[md.index("## Every setting"):md.index("## Best setting")]
    rows = [line for line in section.splitlines() if line.startswith("| 4x4 |")
            or line.startswith("| mine |")]
    assert len(rows) == 2 * 3 * 3 * 4 and sum("(shown)" in r for r in rows) == 2 * 3 * 3
    html = build.html.read_text()
    assert '<table class="sortable every">' in html and "table.sortable th" in html
    csv = pd.read_csv(build.tables_csv)
    others = csv[~csv["shown"]]
    assert set(others["metric"]) == {"found_correct", "ratio_reaching", "ratio_falling",
                                     "ratio_timeout", "episodes_to_plateau",
                                     "episodes_to_correct", "final_path_length"}
    assert len(others) == (2 * 3 * 3 * 4 - 2 * 3 * 3) * 7 and others["report"].isna().all()
    shown = {(r.lake, r.algorithm, r.setting) for r in csv[csv["shown"]].itertuples()}
    assert len(shown) == 2 * 3 and not shown & {
        (r.lake, r.algorithm, r.setting) for r in others.itertuples()}
    means = results.groupby(["lake", "environment", "algorithm", "setting"])[
        "ratio_reaching"].mean()
    reach = others[others["metric"] == "ratio_reaching"]
    assert len(reach) == 54
    for r in reach.itertuples():
        assert r.mean == pytest.approx(means[r.lake, r.environment, r.algorithm, r.setting],
                                       rel=1e-9)
        assert r.low <= r.mean <= r.high and r.of == 3


def test_the_best_setting_without_a_target(tmp_path):
    """A grid study with no target: the tables show each (lake, algorithm) at its best
    setting (the rule of report.best), nothing is compared and no claim is shown; --setting
    closest without a target is refused with one line."""
    out = finished_study(tmp_path, STUDY.replace('    target = "report"\n', ""))
    built = make_report(out, tmp_path / "r", workers=1)
    results = load_results(out)
    best = {(lake, alg): best_by_pandas(results, lake, alg) for lake in ("4x4", "mine")
            for alg in ("mc", "sarsa", "q_learning")}
    chosen = {(r.lake, r.algorithm): r.setting for r in built.tables.itertuples()}
    assert chosen == best
    assert built.tables["report"].isna().all() and not built.claims
    md = built.markdown.read_text()
    assert "The report's claims" not in md and "(report)" not in md
    assert "informative report numbers" not in md and "the best one (the most seeds" in md
    assert "# frozenlab report: the study 'study'" in md
    with pytest.raises(ValueError, match="^--setting closest: there is no target"):
        make_report(out, tmp_path / "c", workers=1, setting="closest")
    # the same study compared with the report on request: its tables carry the report's numbers
    against = make_report(out, tmp_path / "t", workers=1, target="report", setting="best")
    assert against.tables["report"].notna().any()
    assert {(r.lake, r.algorithm): r.setting for r in against.tables.itertuples()} == best
