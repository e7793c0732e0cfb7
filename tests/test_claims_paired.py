"""The claims' paired statistics on constructed data whose answer is known: a paired improvement
that unpaired intervals miss, a worsening that Holm's correction still flags (and a weak effect
it does not), path agreement at its chance rate (not "supported") and above it, claim 5's
reversal as its wording, the competence rule across settings, and old studies without the
newer columns."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import frozenlab
from frozenlab.metrics import bootstrap_diff_ci, paired_difference
from frozenlab.report.claim_checks import (
    NOT_SUPPORTED,
    PARTLY,
    SUPPORTED,
    Evidence,
    claim_1,
    claim_3,
    claim_4,
)
from frozenlab.report.claim_stats import (
    ANY_ENVIRONMENT,
    competent,
    matched,
    paired_comparisons,
    paired_improvement,
    path_agreement,
    sign_flip_p,
)
from frozenlab.report.claims import check_claims
from frozenlab.report.robustness import across_settings

ENVS = ("original", "reshaped", "valid")
RIGHT = (0, 1, 2, 6, 10, 14, 15)
DOWN = (0, 4, 8, 9, 13, 14, 15)
MIDDLE = (0, 4, 5, 6, 10, 14, 15)  # not a path on the built-in lake (5 is a hole): a label


def run(alg, lake, env, seed, setting="default", **values) -> dict:
    out = {"run_id": f"{setting}/{lake}/{env}/{alg}/{seed}", "algorithm": alg, "lake": lake,
           "environment": env, "seed": seed, "setting": setting, "episodes": 1000,
           "ratio_reaching": 0.5, "found_correct": True, "episodes_to_correct": 100}
    out.update(values)
    return out


def scipy_sign_flip(d) -> float:
    """The paired randomization test's two-sided p-value, by scipy (exact up to 9999)."""
    d = np.asarray(d, dtype=float)
    return float(stats.permutation_test(
        (d, np.zeros_like(d)), lambda x, y, axis: np.mean(x - y, axis=axis),
        permutation_type="samples", vectorized=True).pvalue)


def holm_by_hand(p: list[float]) -> list[float]:
    """Holm's adjusted p-values by the textbook loop (sorted step-down, running maximum)."""
    order = sorted(range(len(p)), key=lambda i: p[i])
    out, running = [0.0] * len(p), 0.0
    for rank, i in enumerate(order):
        running = max(running, (len(p) - rank) * p[i])
        out[i] = min(1.0, running)
    return out


# ---------------------------------------------------------------------------- claim 3
def claim_3_frame(sarsa_gain: float, spread: float, seeds: int = 8, **extra) -> pd.DataFrame:
    """Every seed has its own level (0.3 to 0.9 of spread ``spread``), shared by SARSA and
    Q-learning; SARSA is ``sarsa_gain`` above Q-learning in every seed on 10x10, equal to it on
    4x4; Monte Carlo is 0.2 below both."""
    level = 0.6 + spread * np.linspace(-0.5, 0.5, seeds)
    rows = []
    for lake in ("4x4", "10x10"):
        for k in range(seeds):
            gain = sarsa_gain if lake == "10x10" else 0.0
            for alg, ratio in (("mc", level[k] - 0.2), ("q_learning", level[k]),
                               ("sarsa", level[k] + gain)):
                rows.append(run(alg, lake, "original", k, ratio_reaching=float(ratio),
                                **{c: v[alg][k] for c, v in extra.items()}))
    return pd.DataFrame(rows)


def test_claim_3_paired_improvement_that_unpaired_intervals_miss():
    frame = claim_3_frame(sarsa_gain=0.02, spread=0.6)
    big = frame[frame["lake"] == "10x10"]
    sarsa = big.loc[big["algorithm"] == "sarsa", "ratio_reaching"].to_numpy()
    q = big.loc[big["algorithm"] == "q_learning", "ratio_reaching"].to_numpy()
    unpaired = bootstrap_diff_ci(sarsa, q)
    assert unpaired[1] < 0.0 < unpaired[2]  # the seeds' spread hides the gain
    claim = claim_3(Evidence(frame), "c3")
    d10 = claim.numbers["sarsa_minus_q_10x10"]
    assert d10["mean"] == pytest.approx(float(np.mean(sarsa - q)))
    assert d10["n"] == 8 and d10["low"] > 0.0
    assert claim.verdict == SUPPORTED
    assert [h for _, h in claim.parts] == [True, True, True]
    # the same gain in the mean, but not in every seed (seed k's gain uncorrelated with seed
    # k's level, half the seeds losing): not significant, so SARSA does not beat Q-learning
    shuffled = frame.copy()
    mask = (shuffled["lake"] == "10x10") & (shuffled["algorithm"] == "sarsa")
    swing = np.array([0.08, -0.04] * 4)
    shuffled.loc[mask, "ratio_reaching"] = q + swing
    claim = claim_3(Evidence(shuffled), "c3")
    assert claim.numbers["sarsa_minus_q_10x10"]["mean"] == pytest.approx(swing.mean())
    assert claim.numbers["sarsa_minus_q_10x10"]["low"] < 0.0
    assert claim.verdict == PARTLY and claim.parts[2][1] is False


def test_claim_3_shows_the_exploration_confound():
    """During training SARSA reaches 2 points more often; late in training and with the final
    greedy policy Q-learning is ahead: the confound is shown, and the verdict is the ratio's."""
    seeds = 8
    late = {"mc": [0.5] * seeds, "sarsa": [0.90] * seeds, "q_learning": [0.95] * seeds}
    final = {"mc": [0.2] * seeds, "sarsa": [0.95] * seeds, "q_learning": [1.0] * seeds}
    frame = claim_3_frame(0.02, 0.6, seeds, ratio_reaching_late=late,
                          success_probability=final)
    claim = claim_3(Evidence(frame), "c3")
    assert claim.verdict == SUPPORTED
    confounds = claim.numbers["confounds"]
    assert confounds["ratio_reaching_late"]["10x10"]["mean"] == pytest.approx(-0.05)
    assert confounds["success_probability"]["10x10"]["mean"] == pytest.approx(-0.05)
    assert confounds["success_probability"]["10x10"]["high"] == pytest.approx(-0.05)
    assert "last 10% of training: 4x4 -5.0 points [-5.0, -5.0] (8 pairs), 10x10 -5.0" in (
        claim.details[-1])
    assert "final greedy policy: 4x4 -5.0 points" in claim.details[-1]
    # an old study without those columns: "no data" there, the same verdict
    old = claim_3(Evidence(claim_3_frame(0.02, 0.6, seeds)), "c3")
    assert old.verdict == SUPPORTED
    assert old.numbers["confounds"]["ratio_reaching_late"] == {"4x4": None, "10x10": None}
    assert old.details[-1] == ("exploration confound, SARSA − Q-learning: last 10% of "
                               "training: 4x4 no data, 10x10 no data; final greedy policy: "
                               "4x4 no data, 10x10 no data")


# ---------------------------------------------------------------------------- claim 4
def claim_4_frame(seeds: int = 12) -> pd.DataFrame:
    """12 (algorithm, lake) cells, the variants equal to the original in the mean but for
    noise, except SARSA on 4x4 valid, whose ratio of reaching is 0.2 lower in every seed."""
    rng = np.random.default_rng(7)
    rows = []
    for alg in ("mc", "sarsa", "q_learning"):
        for lake in ("4x4", "10x10"):
            base = rng.uniform(0.3, 0.8, seeds)
            steps = rng.uniform(200, 800, seeds)
            for env in ENVS:
                noise = rng.normal(0, 0.05, seeds)
                drop = 0.2 if (alg, lake, env) == ("sarsa", "4x4", "valid") else 0.0
                for k in range(seeds):
                    rows.append(run(alg, lake, env, k, ratio_reaching=base[k] + noise[k] - drop,
                                    episodes_to_correct=steps[k] + 400 * noise[k]))
    return pd.DataFrame(rows)


def test_claim_4_counts_significant_changes_after_holm():
    frame = claim_4_frame()
    claim = claim_4(Evidence(frame), "c4")
    n = claim.numbers
    assert n["comparisons"] == 24
    worse = [c for c in n["cases"] if c["outcome"] == "worse"]
    assert [(c["algorithm"], c["lake"], c["variant"], c["metric"]) for c in worse] == [
        ("sarsa", "4x4", "valid", "ratio_reaching")]
    assert n["worse"] == 1 and n["improved"] == 0 and n["not_significant"] == 23
    assert claim.verdict == NOT_SUPPORTED
    assert n["correction"] == "Holm, family-wise 0.05 over the 24 comparisons"
    # each case's numbers: the paired difference by numpy, the sign-flip test by scipy
    # (exact: 2**12 patterns), Holm's step-down by hand
    raw = []
    for c in n["cases"]:
        cell = frame[(frame["algorithm"] == c["algorithm"]) & (frame["lake"] == c["lake"])]
        a = cell.loc[cell["environment"] == c["variant"], c["metric"]].to_numpy()
        b = cell.loc[cell["environment"] == "original", c["metric"]].to_numpy()
        assert c["mean"] == pytest.approx(float(np.mean(a - b)))
        assert c["variant_mean"] == pytest.approx(float(a.mean()))
        assert c["p_bootstrap"] == paired_difference(a, b)["p"]
        raw.append(scipy_sign_flip(a - b))
    assert [c["p"] for c in n["cases"]] == pytest.approx(raw)
    assert [c["p_holm"] for c in n["cases"]] == pytest.approx(holm_by_hand(raw))


def test_holm_keeps_a_strong_worsening_and_drops_a_weak_effect():
    """A weak improvement significant on its own (raw p < 0.05) is not after correcting for
    the 20 comparisons; a worsening in every seed still is."""
    rng = np.random.default_rng(0)
    null = [{"a": rng.normal(0, 1, 12), "b": rng.normal(0, 1, 12), "better": 1}
            for _ in range(18)]
    weak = {"a": np.linspace(-1, 1, 12) + 0.42, "b": np.zeros(12), "better": 1}
    strong = {"a": np.full(12, 0.3) + rng.normal(0, 0.01, 12), "b": np.ones(12), "better": 1}
    raw_weak = scipy_sign_flip(weak["a"] - weak["b"])
    assert 0.0 < raw_weak < 0.05
    out = paired_comparisons([*null, weak, strong])
    assert out[-2]["outcome"] == "not significant"
    assert out[-2]["p_holm"] >= 0.05
    assert out[-1]["outcome"] == "worse" and out[-1]["p_holm"] < 0.05
    assert "a" not in out[-1] and out[-1]["better"] == 1
    with pytest.raises(ValueError, match=r"cases\[0\]\.better: expected \+1 or -1, got 0"):
        paired_comparisons([{"a": [1.0], "b": [0.0], "better": 0}])


def test_paired_probability_of_improvement_against_counting():
    cases = [{"a": [1.0, 2.0, 3.0], "b": [0.0, 2.0, 4.0], "better": 1},   # win, tie, loss
             {"a": [5.0, 6.0], "b": [9.0, 9.0], "better": -1},            # fewer is better
             {"a": [math.nan], "b": [1.0], "better": 1}]                  # no pair: left out
    out = paired_improvement(cases)
    assert out["tasks"] == 2
    assert out["mean"] == pytest.approx((0.5 + 1.0) / 2)
    assert 0.25 <= out["low"] <= out["mean"] <= out["high"] <= 1.0
    assert paired_improvement([])["tasks"] == 0


# ---------------------------------------------------------------------------- claim 1
def claim_1_evidence(choices: Sequence[tuple[tuple, ...]]):
    """One unit (seed) per entry: Monte Carlo's, SARSA's and Q-learning's final path."""
    rows, paths = [], {}
    for k, unit in enumerate(choices):
        for alg, path in zip(("mc", "sarsa", "q_learning"), unit, strict=True):
            r = run(alg, "4x4", "original", k)
            rows.append(r)
            paths[r["run_id"]] = list(path)
    return Evidence(pd.DataFrame(rows), paths, {"4x4": frozenlab.LakeMap.builtin("4x4")})


def test_chance_level_path_agreement_is_not_supported():
    """Each method ends on RIGHT in 4 of 5 seeds, independently of the others (every
    combination once): most seeds agree (65 of 125), exactly as often as chance says
    (0.8^3 + 0.2^3 = 0.52). Agreement in most seeds is not the three choosing one path."""
    levels = [RIGHT] * 4 + [DOWN]
    claim = claim_1(claim_1_evidence(list(itertools.product(levels, levels, levels))), "c1")
    same = claim.numbers["same_path"]
    assert same["rate"] == pytest.approx(65 / 125)
    assert same["chance"] == pytest.approx(0.8 ** 3 + 0.2 ** 3)
    assert same["above_chance"] is False and same["below_chance"] is False
    assert [h for _, h in claim.parts] == [True, True, False]
    assert claim.verdict == PARTLY
    # three paths, every combination: 3 of 27 agree, chance 1/9
    three = list(itertools.product([RIGHT, DOWN, MIDDLE], repeat=3))
    claim = claim_1(claim_1_evidence(three), "c1")
    assert claim.numbers["same_path"]["rate"] == pytest.approx(1 / 9)
    assert claim.numbers["same_path"]["chance"] == pytest.approx(1 / 9)
    assert claim.verdict != SUPPORTED


def test_paired_path_agreement_above_chance_is_supported():
    """The same shares (RIGHT in 80% of seeds), but seed k leads all three to one path."""
    units = [(p, p, p) for p in [RIGHT] * 20 + [DOWN] * 5]
    claim = claim_1(claim_1_evidence(units), "c1")
    same = claim.numbers["same_path"]
    assert (same["rate"], same["units"]) == (1.0, 25)
    assert same["chance"] == pytest.approx(0.52)
    assert claim.numbers["all_6_step"]["share"] == 1.0
    assert claim.verdict == SUPPORTED
    # the same shares again, each method's one seed in 5 on DOWN falling on other seeds than
    # the others': the three agree less often than chance
    rotated = [(RIGHT if k % 5 else DOWN, RIGHT if (k + 1) % 5 else DOWN,
                RIGHT if (k + 2) % 5 else DOWN) for k in range(200)]
    same = claim_1(claim_1_evidence(rotated), "c1").numbers["same_path"]
    assert same["rate"] == pytest.approx(2 / 5)  # k % 5 in {1, 2}: all three RIGHT
    assert same["chance"] == pytest.approx(0.52)
    assert same["below_chance"] is True


def test_path_agreement_per_stratum_by_hand():
    # stratum x: A always on P; B on P, Q. stratum y: both on Q once, R and Q once
    p, q, r = (0, 1), (0, 2), (0, 3)
    paths = [[p, p, q, r], [p, q, q, q]]
    out = path_agreement(paths, ["x", "x", "y", "y"])
    assert out["rate"] == pytest.approx(2 / 4)
    # x: P 1 * 1/2 = 1/2; y: Q 1/2 * 1 = 1/2; weighted by 2 units each
    assert out["chance"] == pytest.approx(0.5)
    assert path_agreement([[None, p], [None, p]], [0, 0])["rate"] == 0.5  # None agrees with none
    with pytest.raises(ValueError, match="paths: expected 2 units per method"):
        path_agreement([[p, p], [p]], [0, 0])
    assert path_agreement([[]], [])["units"] == 0


def test_matched_pairs_by_environment_and_seed():
    a = pd.DataFrame({"environment": ["o", "o", "v", "o"], "seed": [0, 1, 0, 0]})
    b = pd.DataFrame({"environment": ["v", "o", "o"], "seed": [0, 2, 0]})
    keys, (pa, pb) = matched([a, b])
    assert keys == [("o", 0), ("v", 0)]
    assert pa.tolist() == [0, 2] and pb.tolist() == [2, 0]  # a's repeat of (o, 0) not used
    with pytest.raises(ValueError, match=r"frames\[1\]: expected the columns environment, "
                                         r"seed, lacks seed"):
        matched([a, b.drop(columns="seed")])


# ---------------------------------------------------------------------------- across settings
def c5_rows(setting: str, shares: tuple[float, float, float], seeds: int = 4) -> list[dict]:
    return [run("mc", "10x10", env, k, setting, found_correct=k < round(share * seeds),
                episodes_to_correct=100 if k < round(share * seeds) else None)
            for env, share in zip(ENVS, shares, strict=True) for k in range(seeds)]


def test_claim_5_reversal_is_its_contrast_the_other_way_round():
    """Found on the original lake and in both variants: the claim does not hold, but is not
    reversed either; found on the original lake only: reversed."""
    frame = pd.DataFrame(c5_rows("everywhere", (1.0, 1.0, 1.0))
                         + c5_rows("original only", (1.0, 0.0, 0.5))
                         + c5_rows("as claimed", (0.0, 1.0, 0.75)))
    s = across_settings(Evidence(frame), 5)
    assert s is not None
    assert (s["settings"], s["holds"], s["reversed"]) == (3, 1, 1)
    assert s["incompetent"] is None  # claim 5 asks no competence
    assert s["least_favourable"]["setting"] == "original only"


def test_across_settings_count_only_competent_methods():
    """Claim 3 at two grid points; at one SARSA finds a correct policy in 1 of 4 seeds on
    10x10: left out, and the line says so."""
    rows = []
    for setting, sarsa_found in (("a", 4), ("b", 1)):
        for lake in ("4x4", "10x10"):
            for k in range(4):
                rows += [run("mc", lake, "original", k, setting, ratio_reaching=0.1 + 0.01 * k),
                         run("q_learning", lake, "original", k, setting,
                             ratio_reaching=0.5 + 0.01 * k),
                         run("sarsa", lake, "original", k, setting,
                             ratio_reaching=0.5 + 0.01 * k + (0.1 if lake == "10x10" else 0),
                             found_correct=lake == "4x4" or k < sarsa_found)]
    grid = pd.DataFrame(rows)
    claim = check_claims(Evidence(grid[grid["setting"] == "a"], all_results=grid))[2]
    s = claim.across_settings
    assert s is not None
    assert (s["settings"], s["holds"], s["incompetent"]) == (1, 1, 1)
    assert "1 left out: a compared method correct in under 50% of seeds" in claim.details[-1]
    at_b = grid[grid["setting"] == "b"]
    assert competent(at_b, ("sarsa", "q_learning")) is False
    assert competent(at_b, ("mc",)) is True  # every Monte Carlo run found one
    assert competent(at_b.drop(columns="found_correct"), ("sarsa",)) is None
    # claim 4's rule: the algorithm is competent in one of its environments
    one = pd.DataFrame(c5_rows("x", (0.0, 0.5, 0.0)))
    assert competent(one, ANY_ENVIRONMENT) is True
    assert competent(pd.DataFrame(c5_rows("x", (0.25, 0.25, 0.0))), ANY_ENVIRONMENT) is False
    with pytest.raises(ValueError, match="who: expected algorithm names"):
        competent(one, "sarsa")


def test_sign_flip_p_against_scipy():
    rng = np.random.default_rng(5)
    for n in (2, 4, 7, 12):
        d = rng.normal(0.4, 1.0, n)
        assert sign_flip_p(d) == pytest.approx(scipy_sign_flip(d))
    # four differences of one sign: the bootstrap says 0, two of the 16 patterns are as extreme
    assert paired_difference([1, 2, 3, 4], [0, 0, 0, 0])["p"] == 0.0
    assert sign_flip_p([1, 2, 3, 4]) == 2 / 16
    assert sign_flip_p(np.zeros(5)) == 1.0
    assert sign_flip_p(np.ones(20)) == pytest.approx(1 / 10_000)  # random flips, plus itself
    assert math.isnan(sign_flip_p([math.nan]))
