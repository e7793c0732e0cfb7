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
        part = results[(results["lake"] == "mine") & (results["algorithm"] == alg)]
        found = part["found_correct"].astype(bool)
        score = part.assign(found=found.astype(float),
                            episodes=part["episodes_to_correct"].where(found)).groupby(
            "setting", sort=False)[["found", "ratio_reaching", "episodes"]].mean()
        best = score.sort_values(["found", "ratio_reaching", "episodes"],
                                 ascending=[False, False, True], na_position="last",
                                 kind="stable").index[0]
        assert chosen["mine", alg] == best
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
    assert "A grid study: 216 runs in all, 4 to 4 settings per lake and algorithm" in md
    assert "informative report numbers within the middle 95% of our single runs" in md
    claims = json.loads(build.claims_json.read_text())
    across = {c["number"]: c["across_settings"] for c in claims}
    assert across[1]["settings"] == 4  # the 4 grid points all three algorithms share, on 4x4
    # per lake, algorithm and setting: 2 * 3 * 4 units, each "no data" with this grid's few
    # seeds (claim 4 asks for significance after Holm's correction, out of reach of 3 seeds)
    assert across[4]["settings"] + across[4]["no_data"] == 2 * 3 * 4
    assert 0 <= across[1]["holds"] <= 4 and across[1]["robustness"] in (
        "robust", "fragile", "reversed")
    html = build.html.read_text()
    assert "Sensitivity to the hyperparameters" in html and "Best setting per lake" in html


def test_a_study_with_one_setting_each_chooses_nothing():
    frame = pd.DataFrame({"lake": ["4x4"] * 2, "algorithm": ["mc", "sarsa"],
                          "setting": ["default", "default"], "found_correct": [True, False],
                          "ratio_reaching": [0.5, 0.4]})
    assert choose_settings(frame) == {}
    assert choose_settings(frame.drop(columns="setting")) == {}
