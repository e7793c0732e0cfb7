"""The report's claims across the settings of a grid and across random lakes, on results built by
hand whose answer is known: counts of the settings where a claim holds or is reversed, the
robustness thresholds, pairing of the compared algorithms by setting id, the best-settings
comparison, random 10x10 lakes, and a single-setting study that gets no across keys at all."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import frozenlab
from frozenlab.report.best import best_settings, best_settings_by_cell
from frozenlab.report.claim_checks import (
    CLAIM_CHECKS,
    NO_DATA,
    NOT_SUPPORTED,
    PARTLY,
    SUPPORTED,
    Evidence,
    claim_5,
    hole_adjacency,
)
from frozenlab.report.claims import check_claims
from frozenlab.report.reference import claims as reference_claims
from frozenlab.report.robustness import (
    DOES_NOT_HOLD,
    FRAGILE,
    REVERSED,
    ROBUST,
    SettingsGrid,
    across_lakes,
    across_settings,
    random_lakes,
)

ENVS = ("original", "reshaped", "valid")
SEEDS = 4
#: Monte Carlo's share of seeds with a correct policy per environment, per kind of setting
#: (claim 5): "hold" as the report says, "rev" reversed: most seeds find one on the original
#: lake and at most half in each variant, "none" neither (no seed finds one anywhere), "low"
#: reversed with no seed found in the variants
C5 = {"hold": (0.0, 1.0, 1.0), "rev": (1.0, 0.25, 0.5), "none": (0.0, 0.0, 0.0),
      "low": (1.0, 0.0, 0.0)}


def row(lake, env, alg, setting, seed, *, ratio=0.5, found=True, model=None, **extra) -> dict:
    out = {"run_id": f"{lake}/{env}/{alg}/{setting}/{seed}", "lake": lake, "environment": env,
           "algorithm": alg, "setting": setting, "seed": seed, "episodes": 1000,
           "ratio_reaching": ratio, "found_correct": found,
           "episodes_to_correct": 100 if found else None}
    if model is not None:
        out["model"] = model
    out.update(extra)
    return out


def mc_rows(lake, setting, kind, model=None) -> list[dict]:
    """Monte Carlo on ``lake`` in ``setting``, with seeds finding a correct policy as ``C5``."""
    return [row(lake, env, "mc", setting, seed, found=seed < round(share * SEEDS), model=model)
            for env, share in zip(ENVS, C5[kind], strict=True) for seed in range(SEEDS)]


def c5_frame(kinds: list[str]) -> pd.DataFrame:
    return pd.DataFrame([r for i, kind in enumerate(kinds)
                         for r in mc_rows("10x10", f"alpha={i}", kind)])


# ---------------------------------------------------------------------------- one algorithm
def test_claim_about_one_algorithm_counts_its_settings():
    kinds = ["hold"] * 8 + ["low", "none"]
    grid = c5_frame(kinds)
    calibrated = grid[grid["setting"] == "alpha=0"]
    claim = check_claims(Evidence(calibrated, all_results=grid))[4]
    assert claim.verdict == SUPPORTED  # the verdict is the calibrated setting's
    s = claim.across_settings
    assert s is not None
    assert (s["settings"], s["holds"], s["reversed"], s["no_data"]) == (10, 8, 1, 0)
    # "none" holds only the premise (no seed on the original lake), which a setting that
    # learns nothing gives: not supported, as "low"
    assert s["verdicts"] == {"supported": 8, "not supported": 2}
    assert claim.robustness == s["robustness"] == ROBUST  # 8/10 >= 75%
    # ranked: holding first, then the margin min(reshaped, valid) - original (first on ties)
    assert s["most_favourable"] == {"lake": "10x10", "algorithm": "mc", "setting": "alpha=0",
                                    "verdict": SUPPORTED, "variant_margin": 1.0}
    assert s["least_favourable"]["setting"] == "alpha=8"
    assert s["least_favourable"]["variant_margin"] == -1.0
    assert "unpaired" not in s
    # every setting finds most seeds' correct policy in the variants except "low" and "none":
    # the best is the first with the highest share (2/3 of seeds), alpha=0
    best = s["best_settings"]
    assert best["holds"] is True and best["settings"] == [
        {"lake": "10x10", "algorithm": "mc", "setting": "alpha=0"}]
    assert claim.details[-1] == ("Across 10 settings: holds in 8, reversed in 1 (robust); "
                                 "at each algorithm's best setting: holds")
    assert claim.across_lakes is None


@pytest.mark.parametrize(("kinds", "expected"), [
    (["hold", "hold", "hold", "none"], ROBUST),       # 3/4 = 75% hold
    (["hold", "hold", "none", "none"], FRAGILE),      # 2/4 hold, none reversed
    (["rev", "low", "hold", "none"], REVERSED),       # 2/4 = half reversed
    (["rev", "hold", "hold", "none", "none"], FRAGILE),   # 1/5 reversed, 2/5 hold
    (["hold", "rev"], REVERSED),                      # 1/2 hold < 75%, 1/2 reversed
    (["none", "none", "none"], DOES_NOT_HOLD),        # holds nowhere, reversed nowhere
    (["low", "none", "none"], DOES_NOT_HOLD),         # 1/3 reversed < half, holds nowhere
    (["hold", "none", "none", "none"], FRAGILE),      # holds in some units, fails in others
])
def test_robustness_thresholds(kinds, expected):
    s = across_settings(Evidence(c5_frame(kinds)), 5)
    assert s is not None
    assert s["holds"] == kinds.count("hold")
    assert s["reversed"] == kinds.count("rev") + kinds.count("low")
    assert s["robustness"] == expected


def claim_4_grid(seeds: int) -> pd.DataFrame:
    """The variants improve on the original in setting "a" and are worse in "b", in every
    seed, for each of two algorithms."""
    rows = []
    for alg in ("sarsa", "q_learning"):
        for setting, variant_ratio, variant_k in (("a", 0.8, 50), ("b", 0.2, 900)):
            for env in ENVS:
                for seed in range(seeds):
                    r = row("4x4", env, alg, setting, seed,
                            ratio=0.5 if env == "original" else variant_ratio)
                    r["episodes_to_correct"] = 300 if env == "original" else variant_k
                    rows.append(r)
    return pd.DataFrame(rows)


def test_claim_4_per_lake_algorithm_and_setting():
    """Claim 4's units are (lake, algorithm, setting). With 10 seeds each comparison's
    sign-flip p-value is 2/1024, below 0.05 after Holm's correction over a unit's 4 comparisons
    and over the best settings' 8; with 4 seeds none can be significant (2/16 = 0.125): no
    data."""
    s = across_settings(Evidence(claim_4_grid(SEEDS)), 4)
    assert s is not None
    assert (s["settings"], s["no_data"]) == (0, 4)
    s = across_settings(Evidence(claim_4_grid(10)), 4)
    assert s is not None
    assert (s["settings"], s["holds"], s["reversed"], s["incompetent"]) == (4, 2, 2, 0)
    assert s["robustness"] == REVERSED
    assert s["most_favourable"] == {"lake": "4x4", "algorithm": "sarsa", "setting": "a",
                                    "verdict": SUPPORTED, "share_improved": 1.0}
    assert s["least_favourable"]["setting"] == "b"
    assert s["least_favourable"]["share_improved"] == 0.0
    # best setting of each: every seed found a policy, "a" has the higher mean ratio (0.7)
    assert s["best_settings"]["holds"] is True
    assert {c["setting"] for c in s["best_settings"]["settings"]} == {"a"}


# ---------------------------------------------------------------------------- compared
def c3_rows(setting, ratios: dict, found: dict | None = None) -> list[dict]:
    """Claim 3's rows: ``ratios[(alg, lake)]``, a small symmetric spread over the seeds."""
    found = found or {}
    return [row(lake, "original", alg, setting, seed, ratio=ratio + 0.01 * (seed - 1.5),
                found=found.get((alg, lake), True))
            for (alg, lake), ratio in ratios.items() for seed in range(SEEDS)]


def c3(mc4, sarsa4, q4, mc10, sarsa10, q10) -> dict:
    return {("mc", "4x4"): mc4, ("sarsa", "4x4"): sarsa4, ("q_learning", "4x4"): q4,
            ("mc", "10x10"): mc10, ("sarsa", "10x10"): sarsa10, ("q_learning", "10x10"): q10}


def test_compared_claim_pairs_settings_by_id():
    holds = c3(0.5, 0.9, 0.9, 0.1, 0.8, 0.6)
    reverse = c3(0.5, 0.9, 0.9, 0.1, 0.5, 0.7)   # Q-learning beats SARSA on 10x10
    rows = c3_rows("alpha=0.1", holds) + c3_rows("alpha=0.5", reverse)
    # Monte Carlo's own axis value: no partner
    rows += c3_rows("alpha=visit_count", {k: v for k, v in holds.items() if k[0] == "mc"})
    # SARSA and Q-learning share this one but Monte Carlo lacks it: no partner either
    rows += c3_rows("alpha=0.9", {k: v for k, v in holds.items() if k[0] != "mc"})
    grid = pd.DataFrame(rows)
    s = across_settings(Evidence(grid), 3)
    assert s is not None
    # the two ids without a partner, on each of the two lakes
    assert (s["settings"], s["holds"], s["reversed"], s["unpaired"]) == (2, 1, 1, 4)
    assert s["robustness"] == REVERSED   # 1/2 hold < 75%, 1/2 reversed >= 50%

    def diff(setting):
        at = grid[(grid["setting"] == setting) & (grid["lake"] == "10x10")]
        sarsa = at.loc[at["algorithm"] == "sarsa", "ratio_reaching"].to_numpy()
        q = at.loc[at["algorithm"] == "q_learning", "ratio_reaching"].to_numpy()
        return sarsa.mean() - q.mean()

    assert s["most_favourable"]["setting"] == "alpha=0.1"
    assert s["most_favourable"]["sarsa_minus_q_10x10"] == pytest.approx(diff("alpha=0.1"))
    assert s["least_favourable"]["setting"] == "alpha=0.5"
    assert s["least_favourable"]["sarsa_minus_q_10x10"] == pytest.approx(diff("alpha=0.5"))
    claim = check_claims(Evidence(grid[grid["setting"] == "alpha=0.1"], all_results=grid))[2]
    assert claim.verdict == SUPPORTED and claim.robustness == REVERSED
    assert claim.details[-1].startswith(
        "Across 2 grid points shared by the algorithms: holds in 1, reversed in 1 (reversed) "
        "[4 without a partner skipped]; at each algorithm's best setting: ")


def test_a_claim_about_two_lakes_pairs_their_settings_by_grid_index():
    """The lakes' ids differ (their training lengths do): the k-th id shared by the algorithms
    on 4x4 goes with the k-th on 10x10; an id beyond the shorter lake's has no partner."""
    holds = c3(0.5, 0.9, 0.9, 0.1, 0.8, 0.6)
    reverse = c3(0.5, 0.9, 0.9, 0.1, 0.5, 0.7)

    def on(lake, ratios):
        return {k: v for k, v in ratios.items() if k[1] == lake}

    rows = (c3_rows("episodes=300,alpha=0.1", on("4x4", holds))
            + c3_rows("episodes=300,alpha=0.5", on("4x4", reverse))
            + c3_rows("episodes=300,alpha=0.9", on("4x4", holds))
            + c3_rows("episodes=5000,alpha=0.1", on("10x10", holds))
            + c3_rows("episodes=5000,alpha=0.5", on("10x10", reverse)))
    s = across_settings(Evidence(pd.DataFrame(rows)), 3)
    assert s is not None
    assert (s["settings"], s["holds"], s["reversed"], s["unpaired"]) == (2, 1, 1, 1)
    assert s["most_favourable"]["setting"] == (
        "4x4: episodes=300,alpha=0.1 | 10x10: episodes=5000,alpha=0.1")
    assert s["least_favourable"]["setting"] == (
        "4x4: episodes=300,alpha=0.5 | 10x10: episodes=5000,alpha=0.5")


def test_best_settings_compare_each_algorithm_at_its_own_best():
    """At the same grid point Q-learning beats SARSA on 10x10 in both settings, but SARSA's best
    setting (A: every seed found a correct policy) beats Q-learning's (B: the only one where its
    seeds found one, despite A's higher ratio), so the claim holds at the best settings. On 4x4
    every seed finds one and Q-learning's best is B, its higher mean ratio."""
    a = c3(0.5, 0.9, 0.9, 0.1, 0.8, 0.9)
    b = c3(0.5, 0.9, 0.91, 0.1, 0.4, 0.6)
    rows = (c3_rows("A", a, {("sarsa", "10x10"): True, ("q_learning", "10x10"): False,
                             ("mc", "10x10"): False})
            + c3_rows("B", b, {("sarsa", "10x10"): False, ("q_learning", "10x10"): True,
                               ("mc", "10x10"): False}))
    s = across_settings(Evidence(pd.DataFrame(rows)), 3)
    assert s is not None
    # at each grid point SARSA or Q-learning finds no correct policy on 10x10: not competent,
    # left out; Monte Carlo finds none either, but claim 3 does not ask it to
    assert (s["settings"], s["holds"], s["reversed"], s["incompetent"]) == (0, 0, 0, 2)
    assert s["robustness"] is None
    best = s["best_settings"]
    assert best["competent"] is True
    chosen = {(c["algorithm"], c["lake"]): c["setting"] for c in best["settings"]}
    assert chosen == {("mc", "4x4"): "A", ("sarsa", "4x4"): "A", ("q_learning", "4x4"): "B",
                      ("mc", "10x10"): "A", ("sarsa", "10x10"): "A",
                      ("q_learning", "10x10"): "B"}
    assert best["holds"] is True and best["reversed"] is False
    assert best["sarsa_minus_q_10x10"] == pytest.approx(0.8 - 0.6)


def c5_episode_rows(episodes: dict[str, float]) -> list[dict]:
    """Monte Carlo on 10x10 in the settings of ``episodes`` (in that grid order), each as
    claim 5 says ("hold": no seed correct on the original lake, all in the variants) with the
    same ratio of reaching, its seeds that found a correct policy needing ``episodes[s]``."""
    return [row("10x10", env, "mc", setting, seed, found=share == 1.0, ratio=0.5,
                episodes_to_correct=n if share == 1.0 else None)
            for setting, n in episodes.items()
            for env, share in zip(ENVS, C5["hold"], strict=True) for seed in range(SEEDS)]


def test_one_best_setting_rule_for_the_claims_and_the_table():
    """Settings tied on seeds correct and ratio of reaching: the best is the one needing the
    fewest episodes to a correct policy (b), for the claims (pooled over the environments) as
    for the table of best settings (per environment); tied on that too, the first in grid
    order."""
    frame = pd.DataFrame(c5_episode_rows({"a": 300.0, "b": 100.0, "c": 100.0}))
    assert best_settings_by_cell(frame) == {("10x10", "mc"): "b"}
    assert SettingsGrid(frame).best("10x10", "mc") == "b"
    s = across_settings(Evidence(frame), 5)
    assert s is not None
    assert s["best_settings"]["settings"] == [{"lake": "10x10", "algorithm": "mc",
                                               "setting": "b"}]
    table = best_settings(frame)
    # the original lake: no seed correct anywhere, so all tie and grid order picks a
    assert dict(zip(table["environment"], table["setting"], strict=True)) == {
        "original": "a", "reshaped": "b", "valid": "b"}
    # grid order is the order the settings' first runs come in
    flipped = pd.DataFrame(c5_episode_rows({"c": 100.0, "b": 100.0, "a": 300.0}))
    assert best_settings_by_cell(flipped) == {("10x10", "mc"): "c"}
    assert set(best_settings(flipped)["setting"]) == {"c"}


def test_path_claim_without_paths_is_no_data_in_that_setting():
    """Claim 1 in two settings, final paths read for the runs of one and for Monte Carlo's only
    in the other: one setting evaluated (too few for a robustness), the other no data."""
    lake = frozenlab.LakeMap.builtin("4x4")
    right = [0, 1, 2, 6, 10, 14, 15]
    rows = [row("4x4", "original", alg, setting, seed)
            for setting in ("A", "B") for alg in ("mc", "sarsa", "q_learning")
            for seed in range(SEEDS)]
    grid = pd.DataFrame(rows)
    paths = {rid: right for rid, st, alg in zip(grid["run_id"], grid["setting"],
                                                 grid["algorithm"], strict=True)
             if st == "A" or alg == "mc"}
    s = across_settings(Evidence(grid, paths, {"4x4": lake}), 1)
    assert s is not None
    assert (s["settings"], s["holds"], s["no_data"], s["unpaired"]) == (1, 1, 1, 0)
    assert s["robustness"] is None
    # every seed agrees, so does chance: the rate of 1 is above it, the margin 0
    assert s["most_favourable"] == {"setting": "A", "verdict": SUPPORTED,
                                    "same_path_above_chance": 0.0}
    # with every path, in setting B each method ends on either 6-step path in half the seeds,
    # paired so that the three never agree, against a chance rate of 1/8 + 1/8: reversed
    down = [0, 4, 8, 9, 13, 14, 15]
    for rid, st, alg, seed in zip(grid["run_id"], grid["setting"], grid["algorithm"],
                                  grid["seed"], strict=True):
        if st == "B":
            paths[rid] = right if (seed < 2) == (alg != "sarsa") else down
    s = across_settings(Evidence(grid, paths, {"4x4": lake}), 1)
    assert s is not None
    assert (s["settings"], s["holds"], s["reversed"], s["no_data"]) == (2, 1, 1, 0)
    assert s["robustness"] == REVERSED
    assert s["least_favourable"]["same_path_above_chance"] == pytest.approx(-0.25)


# ---------------------------------------------------------------------------- random lakes
def test_random_lakes_by_model_size_and_calibrated_setting():
    """Claim 5 on random lakes named <base>-<k>, sized by the results' ``model`` column: the
    4x4 group is left out; each random lake, absent from ``results``, is taken at the setting
    Monte Carlo has on 10x10 in ``results`` (b), not at its best (a)."""
    rows = mc_rows("10x10", "a", "hold", "lake 10x10") + mc_rows("10x10", "b", "hold",
                                                                 "lake 10x10")
    for k in range(4):
        rows += mc_rows(f"random10x10-{k}", "a", "hold", "lake 10x10")
        rows += mc_rows(f"random10x10-{k}", "b", "hold" if k < 3 else "low", "lake 10x10")
    rows += mc_rows("random4x4-0", "a", "rev", "lake 4x4")
    grid = pd.DataFrame(rows)
    results = grid[(grid["lake"] == "10x10") & (grid["setting"] == "b")]
    evidence = Evidence(results, all_results=grid)
    assert random_lakes(evidence) == {"random10x10": [f"random10x10-{k}" for k in range(4)]}
    lk = across_lakes(evidence, 5)
    assert lk is not None
    assert (lk["lakes"], lk["holds"], lk["reversed"], lk["no_data"]) == (4, 3, 1, 0)
    assert lk["groups"] == {"random10x10": 4}
    assert lk["robustness"] == ROBUST  # 3 of 4 hold: 75%
    assert lk["least_favourable"] == {"lake": "random10x10-3", "verdict": "not supported",
                                      "variant_margin": -1.0}
    assert across_lakes(evidence, 1) is None and across_lakes(evidence, 4) is None
    claim = check_claims(evidence)[4]
    assert claim.across_lakes == lk
    assert claim.details[-1].endswith("across 4 random 10x10 lakes: holds in 3, reversed in 1 "
                                      "(robust)")


def corridor_lake() -> frozenlab.LakeMap:
    """10x10, holes in row 1 at columns 2-8: the path along row 0 passes 8 cells next to a hole,
    the path down column 0 none; both are shortest (18 moves)."""
    rows = ["S" + "F" * 9, "FF" + "H" * 7 + "F"] + ["F" * 10] * 7 + ["F" * 9 + "G"]
    return frozenlab.LakeMap(rows)


def test_random_lakes_by_lake_maps_for_a_path_claim():
    lake = corridor_lake()
    along = [c for c in range(10)] + [r * 10 + 9 for r in range(1, 10)]
    down = [r * 10 for r in range(10)] + [90 + c for c in range(1, 10)]
    assert hole_adjacency(lake, along) == pytest.approx(8 / 18)
    assert hole_adjacency(lake, down) == 0.0
    rows, paths = [], {}
    for k in range(3):
        for alg in ("sarsa", "q_learning"):
            for seed in range(SEEDS):
                r = row(f"maze-{k}", "original", alg, "default", seed)
                rows.append(r)
                swap = k == 2  # SARSA along the holes, Q-learning away from them: reversed
                paths[r["run_id"]] = (down if (alg == "sarsa") != swap else along)
    rows += [row("maze4-0", "original", alg, "default", 0) for alg in ("sarsa", "q_learning")]
    frame = pd.DataFrame(rows)
    lakes = {f"maze-{k}": lake for k in range(3)}
    lakes["maze4-0"] = frozenlab.LakeMap.builtin("4x4")
    evidence = Evidence(frame, paths, lakes)
    lk = across_lakes(evidence, 2)
    assert lk is not None
    assert (lk["lakes"], lk["holds"], lk["reversed"]) == (3, 2, 1)
    assert lk["groups"] == {"maze": 3}
    assert lk["most_favourable"]["hole_adjacency_margin"] == pytest.approx(8 / 18)
    assert lk["least_favourable"] == {"lake": "maze-2", "verdict": "partly",
                                      "hole_adjacency_margin": pytest.approx(-8 / 18)}
    claim = check_claims(evidence)[1]
    assert claim.verdict == NO_DATA  # no lake is named 10x10
    assert claim.across_settings is None and claim.robustness is None
    assert claim.details[-1] == "Across 3 random 10x10 lakes: holds in 2, reversed in 1 (fragile)"


# ---------------------------------------------------------------------------- one setting
def single_setting_frame() -> pd.DataFrame:
    rng = np.random.default_rng(3)
    rows = []
    for lake in ("4x4", "10x10"):
        for env in ENVS:
            for alg in ("mc", "sarsa", "q_learning"):
                for seed in range(SEEDS):
                    ok = bool(rng.uniform() < 0.6)
                    rows.append(row(lake, env, alg, "default", seed,
                                    ratio=float(rng.uniform()), found=ok))
    return pd.DataFrame(rows)


def test_single_setting_study_gets_no_across_keys():
    frame = single_setting_frame()
    texts = reference_claims()
    plain = [check(Evidence(frame), text).to_dict()
             for check, text in zip(CLAIM_CHECKS, texts, strict=True)]
    for evidence in (Evidence(frame), Evidence(frame, all_results=frame),
                     Evidence(frame.drop(columns="setting"))):
        claims = check_claims(evidence)
        for claim, before in zip(claims, plain, strict=True):
            d = claim.to_dict()
            assert d["across_settings"] is None and d["across_lakes"] is None
            assert d["robustness"] is None
            assert d == before  # the check's own output, whose new keys are None
    assert across_settings(Evidence(frame), 3) is None


def test_claims_json_holds_the_across_keys():
    grid = c5_frame(["hold", "low", "none"])
    stored = json.loads(json.dumps([c.to_dict() for c in check_claims(Evidence(grid))]))
    five = stored[4]
    assert five["robustness"] == FRAGILE
    assert five["across_settings"]["settings"] == 3
    assert five["across_settings"]["best_settings"]["holds"] is True
    assert five["across_lakes"] is None
    assert stored[0]["across_settings"] is None and stored[1]["across_settings"] is None
    # claim 3 names Monte Carlo on 10x10, which has 3 settings, but no partner for any
    three = stored[2]["across_settings"]
    assert (three["settings"], three["unpaired"], three["robustness"]) == (0, 3, None)
    assert three["most_favourable"] is None
    assert stored[2]["details"][-1] == ("Across grid points shared by the algorithms: none "
                                        "evaluated [3 without a partner skipped]; at each "
                                        "algorithm's best setting: no data")


def test_bad_inputs():
    frame = c5_frame(["hold"])
    with pytest.raises(ValueError, match="all_results: expected a pandas DataFrame"):
        Evidence(frame, all_results=[1, 2])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="all_results: .* lacks environment"):
        Evidence(frame, all_results=frame.drop(columns="environment"))
    with pytest.raises(ValueError, match="number: expected a claim number from 1 to 5, got 9"):
        across_settings(Evidence(frame), 9)


@pytest.mark.parametrize(("shares", "verdict"), [
    ((0.0, 1.0, 1.0), SUPPORTED),
    ((0.0, 1.0, 0.0), PARTLY),        # one part beyond the premise holds
    ((0.0, 0.0, 0.25), NOT_SUPPORTED),  # only the premise, which learning nothing gives
    ((1.0, 0.0, 0.0), NOT_SUPPORTED),
])
def test_partly_needs_a_part_that_learning_nothing_does_not_give(shares, verdict):
    rows = [row("10x10", env, "mc", "default", seed, found=seed < round(share * SEEDS))
            for env, share in zip(ENVS, shares, strict=True) for seed in range(SEEDS)]
    claim = claim_5(Evidence(pd.DataFrame(rows)), "text")
    assert claim.verdict == verdict
