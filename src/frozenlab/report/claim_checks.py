"""The report's five claims, each checked against one set of results.

One function per claim (``claim_1`` ... ``claim_5``, in the order of ``report_tables.json``). Each
splits its claim into parts that can be measured, measures them on the results table (and on the
final greedy paths, for the path claims), and returns a :class:`Claim`: the verdict
(``supported`` when every part holds, ``not supported`` when none does, ``partly`` otherwise,
``no data`` when the study lacks the runs the claim is about) and the numbers that say so. Nothing
here is written by hand about the outcome. How a claim fares across the settings of a grid and
across random lakes is :mod:`frozenlab.report.robustness`' job.

Conventions: "an algorithm does X" means it does X in more than half of its seeds; rates are
pooled over the environments of a lake unless the claim names one. Runs are paired seed k
against seed k (:mod:`frozenlab.report.claim_stats`): two algorithms within each (lake,
environment), an environment variant and the original within each (lake, algorithm), and every
interval of a comparison is a paired bootstrap (:func:`frozenlab.metrics.paired_difference`).
A difference is "similar" when it is within 2 percentage points or its 95% paired interval
holds zero; claim 4's many comparisons are corrected together by Holm's method.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .._files import jsonable
from ..algorithms import LABELS
from ..metrics import bootstrap_ci
from .claim_stats import (
    ALPHA,
    matched,
    paired_comparisons,
    paired_improvement,
    paired_metric,
    path_agreement,
    sign_flip_floor,
)
from .columns import flags

__all__ = ["Claim", "Evidence", "CLAIM_CHECKS", "claim_1", "claim_2", "claim_3", "claim_4",
           "claim_5", "hole_adjacency", "SUPPORTED", "NOT_SUPPORTED", "PARTLY", "NO_DATA",
           "SIMILAR", "CONFOUNDS", "points_text"]

SUPPORTED, NOT_SUPPORTED, PARTLY, NO_DATA = "supported", "not supported", "partly", "no data"
#: |difference| of two ratios below which they count as similar.
SIMILAR = 0.02


@dataclass
class Claim:
    """A claim of the report and what our data says about it."""

    number: int
    text: str
    verdict: str
    parts: list[tuple[str, bool | None]] = field(default_factory=list)  # (statement, holds)
    numbers: dict = field(default_factory=dict)
    details: list[str] = field(default_factory=list)
    #: the claim in every setting of the grid (see the module docstring), or None
    across_settings: dict | None = None
    #: the claim on every random 10x10 lake, or None
    across_lakes: dict | None = None
    #: ``robust``, ``reversed``, ``fragile`` or ``does not hold`` across settings; None with
    #: fewer than 2
    robustness: str | None = None
    #: the claim's verdict at the common setting (from a shipped summary), or None
    at_common: dict | None = None

    def to_dict(self) -> dict:
        return {"number": self.number, "text": self.text, "verdict": self.verdict,
                "parts": [{"statement": s, "holds": h} for s, h in self.parts],
                "numbers": jsonable(self.numbers), "details": list(self.details),
                "across_settings": jsonable(self.across_settings),
                "across_lakes": jsonable(self.across_lakes), "robustness": self.robustness,
                "at_common": jsonable(self.at_common)}


@dataclass
class Evidence:
    """What the claims are measured on: the results table (one row per run), and for the path
    claims the final greedy path of each run (``run_id -> states``), the lake of each lake name,
    and an optimal path per lake (value iteration) to compare against.

    ``all_results`` is the whole grid (every setting and lake) that the claims are also checked
    across; None means ``results`` itself. ``paths`` may cover runs of either."""

    results: pd.DataFrame
    paths: dict = field(default_factory=dict)
    lakes: dict = field(default_factory=dict)
    optimal_paths: dict = field(default_factory=dict)
    all_results: pd.DataFrame | None = None

    def __post_init__(self):
        if self.all_results is None:
            return
        if not isinstance(self.all_results, pd.DataFrame):
            raise ValueError(f"all_results: expected a pandas DataFrame or None, got "
                             f"{type(self.all_results).__name__}")
        missing = [c for c in ("run_id", "lake", "environment", "algorithm")
                   if c not in self.all_results.columns]
        if missing:
            raise ValueError(f"all_results: expected the columns run_id, lake, environment, "
                             f"algorithm, lacks {', '.join(missing)}")

    @property
    def grid(self) -> pd.DataFrame:
        """The rows the claims are checked across: ``all_results``, else ``results``."""
        return self.results if self.all_results is None else self.all_results

    def rows(self, algorithm=None, lake=None, environment=None) -> pd.DataFrame:
        r = self.results
        mask = np.ones(len(r), dtype=bool)
        for column, value in (("algorithm", algorithm), ("lake", lake),
                              ("environment", environment)):
            if value is not None:
                mask &= r[column].to_numpy(dtype=object) == value
        return r[mask]


def _verdict(parts, trivial: tuple[int, ...] = ()) -> str:
    """``supported`` when every part holds, ``partly`` when some do and one of them is not
    ``trivial`` (the indexes of the parts that a setting learning nothing or any converged
    policy would also give), ``not supported`` otherwise; ``no data`` when a part could not be
    checked."""
    held = [h for _, h in parts]
    if any(h is None for h in held):
        return NO_DATA
    if all(held):
        return SUPPORTED
    if not any(h for i, h in enumerate(held) if i not in trivial):
        return NOT_SUPPORTED
    return PARTLY


def _pct(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:.1f}%"


def hole_adjacency(lake, path) -> float:
    """Share of the non-terminal cells on ``path`` that have a hole as a 4-neighbour (lower = the
    path keeps further from the holes)."""
    grid = lake.grid
    nrows, ncols = lake.shape
    cells = [divmod(int(s), ncols) for s in path]
    cells = [(r, c) for r, c in cells if grid[r, c] not in "HG"]
    if not cells:
        return math.nan
    near = 0
    for r, c in cells:
        for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < nrows and 0 <= cc < ncols and grid[rr, cc] == "H":
                near += 1
                break
    return near / len(cells)


def _goal_paths(evidence: Evidence, rows: pd.DataFrame) -> list[tuple | None]:
    """Each run's final greedy path if it ends at the goal, else None."""
    return [_goal_path(evidence, run_id, lake)
            for run_id, lake in zip(rows["run_id"], rows["lake"], strict=True)]


def _goal_path(evidence: Evidence, run_id, lake_name) -> tuple | None:
    """The run's final greedy path if it ends at the goal, else None."""
    path = evidence.paths.get(run_id)
    lake = evidence.lakes.get(lake_name)
    if path is None or lake is None:
        return None
    r, c = divmod(int(path[-1]), lake.ncols)
    return tuple(int(s) for s in path) if lake.grid[r, c] == "G" else None


# ---------------------------------------------------------------------------- the claims
_THREE = ("mc", "sarsa", "q_learning")


def claim_1(evidence: Evidence, text: str) -> Claim:
    """On 4x4 all three algorithms choose the same 6-step path.

    Paired by seed: a unit is an (environment, seed) all three ran, their final greedy paths
    compared. Parts: all three end on a 6-step path in most units; on the same path in most
    units; and on one more often than chance (:func:`~frozenlab.report.claim_stats.
    path_agreement`: the paired rate's 95% interval above the rate if each method's paths were
    re-paired with random seeds of the environment): each one's favourite (or a tie-break)
    coinciding is not the three choosing one path."""
    rows = {a: evidence.rows(a, "4x4") for a in _THREE}
    if any(r.empty for r in rows.values()) or not evidence.paths:
        return Claim(1, text, NO_DATA, [("Monte Carlo, SARSA and Q-learning ran on 4x4", None)])
    numbers: dict = {}
    details = []
    for algorithm in _THREE:
        goal_paths = _goal_paths(evidence, rows[algorithm])
        six = [p for p in goal_paths if p is not None and len(p) - 1 == 6]
        counts = Counter(six)
        modal = counts.most_common(1)[0] if counts else None
        n = len(rows[algorithm])
        numbers[algorithm] = {"seeds": n, "share_6_step_path": len(six) / n,
                              "modal_path": list(modal[0]) if modal else None,
                              "modal_path_share": modal[1] / n if modal else 0.0}
        details.append(f"{LABELS[algorithm]}: {_pct(len(six) / n)} of {n} runs end on a "
                       f"6-step path to the goal; most common path "
                       f"{_fmt_path(modal[0] if modal else None)} "
                       f"({_pct(numbers[algorithm]['modal_path_share'])} of runs)")
    keys, positions = matched([rows[a] for a in _THREE])
    paths = [_goal_paths(evidence, rows[a].iloc[p]) for a, p in zip(_THREE, positions,
                                                                     strict=True)]
    six_all = np.array([all(p is not None and len(p) - 1 == 6 for p in unit)
                        for unit in zip(*paths, strict=True)], dtype=float)
    m6, lo6, hi6 = bootstrap_ci(six_all)
    same = path_agreement(paths, [k[0] for k in keys])
    numbers["units"] = len(keys)
    numbers["all_6_step"] = {"share": m6, "low": lo6, "high": hi6}
    numbers["same_path"] = same
    if not keys:
        return Claim(1, text, NO_DATA, [("the three ran with shared seeds on 4x4", None)],
                     numbers, details)
    details.append(f"paired by seed, in {len(keys)} (environment, seed) units: all three end "
                   f"on a 6-step path in {_pct(m6)} [{_pct(lo6)}, {_pct(hi6)}], on the same "
                   f"path in {_pct(same['rate'])} [{_pct(same['low'])}, {_pct(same['high'])}] "
                   f"against {_pct(same['chance'])} by chance (seeds re-paired at random)")
    parts: list[tuple[str, bool | None]]
    parts = [("paired by seed, all three end on a 6-step path in most units", m6 > 0.5),
             ("paired by seed, all three end on the same path in most units",
              same["rate"] > 0.5),
             ("they end on the same path more often than chance (paired rate's 95% interval "
              "above the chance rate)", same["above_chance"])]
    # a 6-step path is the shortest: any converged policy gives the first part
    return Claim(1, text, _verdict(parts, trivial=(0,)), parts, numbers, details)


def _fmt_path(path) -> str:
    return "none" if path is None else "→".join(str(s) for s in path)


def claim_2(evidence: Evidence, text: str) -> Claim:
    """On 10x10 Q-learning learns an optimal policy that moves directly to the goal; SARSA learns
    a near-optimal policy that first moves away from holes."""
    lake = evidence.lakes.get("10x10")
    q_rows = evidence.rows("q_learning", "10x10")
    s_rows = evidence.rows("sarsa", "10x10")
    if q_rows.empty or s_rows.empty or lake is None or not evidence.paths:
        return Claim(2, text, NO_DATA, [("Q-learning and SARSA ran on 10x10", None)])
    shortest = lake.shortest_path_length()
    q_paths = _goal_paths(evidence, q_rows)
    s_paths = _goal_paths(evidence, s_rows)
    q_optimal = sum(p is not None and len(p) - 1 == shortest for p in q_paths) / len(q_rows)
    s_correct = [p for p in s_paths if p is not None]
    s_share = len(s_correct) / len(s_rows)
    q_correct = [p for p in q_paths if p is not None]
    comparator = "Q-learning's paths"
    if q_correct:
        q_adj = float(np.mean([hole_adjacency(lake, p) for p in q_correct]))
    elif evidence.optimal_paths.get("10x10") is not None:
        q_adj = hole_adjacency(lake, evidence.optimal_paths["10x10"])
        comparator = "the optimal path of value iteration"
    else:
        q_adj = math.nan
    s_adj = float(np.mean([hole_adjacency(lake, p) for p in s_correct])) if s_correct else math.nan
    s_len = float(np.mean([len(p) - 1 for p in s_correct])) if s_correct else math.nan
    away = s_share > 0.5 and math.isfinite(q_adj) and math.isfinite(s_adj) and s_adj < q_adj
    numbers = {"shortest_path_length": shortest, "q_learning_share_optimal": q_optimal,
               "sarsa_share_correct": s_share, "sarsa_mean_path_length": s_len,
               "sarsa_hole_adjacency": s_adj, "comparator_hole_adjacency": q_adj,
               "comparator": comparator}
    details = [
        f"Q-learning: {_pct(q_optimal)} of {len(q_rows)} runs end on a shortest "
        f"({shortest}-step) path",
        f"SARSA: {_pct(s_share)} of {len(s_rows)} runs reach the goal"
        + (f", mean path length {s_len:.1f} steps" if s_correct else ""),
        f"cells of the path next to a hole: SARSA {_pct(s_adj)}, {comparator} {_pct(q_adj)}",
    ]
    parts: list[tuple[str, bool | None]]
    parts = [("Q-learning ends on a shortest path in most runs", q_optimal > 0.5),
             ("SARSA reaches the goal in most runs on paths that keep further from the holes",
              away)]
    return Claim(2, text, _verdict(parts), parts, numbers, details)


def _ratio_by_algorithm(evidence: Evidence, lake: str) -> dict[str, np.ndarray]:
    out = {}
    for algorithm in ("mc", "sarsa", "q_learning"):
        rows = evidence.rows(algorithm, lake)
        if not rows.empty:
            out[algorithm] = pd.to_numeric(rows["ratio_reaching"]).to_numpy(dtype=float)
    return out


def _paired(evidence: Evidence, lake: str, a: str, b: str, metric: str) -> dict | None:
    """Algorithm ``a`` minus ``b`` on ``metric`` on ``lake`` (:func:`~frozenlab.report.
    claim_stats.paired_metric`: seed k against seed k in each environment), or None."""
    return paired_metric(evidence.rows(a, lake), evidence.rows(b, lake), metric)


def points_text(d: dict | None) -> str:
    """A paired difference of shares (``metrics.paired_difference``) in points, with its
    interval and its number of pairs; "no data" without pairs."""
    if d is None or d["n"] == 0:
        return "no data"
    return (f"{100 * d['mean']:+.1f} points [{100 * d['low']:+.1f}, {100 * d['high']:+.1f}] "
            f"({d['n']} pairs)")


#: the readings of SARSA − Q-learning beside the ratio of reaching over all of training, for
#: the exploration confound of claim 3: the behaviour once ε has decayed, the final policy
CONFOUNDS = {"ratio_reaching_late": "last 10% of training",
             "success_probability": "final greedy policy"}


def claim_3(evidence: Evidence, text: str, *, cell_intervals: bool = True) -> Claim:
    """Monte Carlo performs worst on both maps; SARSA and Q-learning are similar on 4x4; SARSA
    beats Q-learning on 10x10 (ratio of reaching).

    Every comparison is paired, seed k against seed k in each environment
    (:func:`frozenlab.metrics.paired_difference`). Beside the verdict, the SARSA − Q-learning
    comparison is repeated on the share of reaching over the last 10% of training and on the
    final greedy policy's success probability (:data:`CONFOUNDS`, ``numbers["confounds"]``;
    "no data" for a study without them): the ratio over training also measures exploration.

    ``cell_intervals=False`` leaves out the interval of each algorithm's mean (NaN) and the
    confounds, which the verdict does not use (the claim across settings runs it so)."""
    read = ("algorithm", "lake", "environment", "seed", "ratio_reaching", *CONFOUNDS)
    evidence = Evidence(evidence.results[[c for c in read if c in evidence.results.columns]])
    small, big = _ratio_by_algorithm(evidence, "4x4"), _ratio_by_algorithm(evidence, "10x10")
    if len(small) < 3 or len(big) < 3:
        return Claim(3, text, NO_DATA, [("all three algorithms ran on 4x4 and 10x10", None)])
    numbers: dict = {}
    details = []
    worst = True
    for lake, data in (("4x4", small), ("10x10", big)):
        means = {a: (bootstrap_ci(v) if cell_intervals else _mean_only(v))
                 for a, v in data.items()}
        numbers[lake] = {a: {"mean": m, "low": lo, "high": hi} for a, (m, lo, hi) in
                         means.items()}
        details.append(f"{lake} ratio of reaching: " + ", ".join(
            f"{LABELS[a]} {_pct(m)} [{_pct(lo)}, {_pct(hi)}]" for a, (m, lo, hi) in
            means.items()))
        for other in ("sarsa", "q_learning"):
            d = _paired(evidence, lake, "mc", other, "ratio_reaching")
            numbers[f"mc_minus_{other}_{lake}"] = d
            worst &= d is not None and d["n"] > 0 and d["high"] < 0.0
    d4 = _paired(evidence, "4x4", "sarsa", "q_learning", "ratio_reaching")
    d10 = _paired(evidence, "10x10", "sarsa", "q_learning", "ratio_reaching")
    assert d4 is not None and d10 is not None  # the ratio of reaching is read above
    similar = d4["n"] > 0 and (abs(d4["mean"]) <= SIMILAR or d4["low"] <= 0.0 <= d4["high"])
    beats = d10["n"] > 0 and d10["low"] > 0.0
    numbers["sarsa_minus_q_4x4"] = d4
    numbers["sarsa_minus_q_10x10"] = d10
    details.append(f"Monte Carlo − SARSA, paired: 4x4 {points_text(numbers['mc_minus_sarsa_4x4'])}"
                   f", 10x10 {points_text(numbers['mc_minus_sarsa_10x10'])}; Monte Carlo − "
                   f"Q-learning: 4x4 {points_text(numbers['mc_minus_q_learning_4x4'])}, 10x10 "
                   f"{points_text(numbers['mc_minus_q_learning_10x10'])}")
    details.append(f"SARSA − Q-learning, paired by seed: 4x4 {points_text(d4)}, 10x10 "
                   f"{points_text(d10)}")
    if cell_intervals:
        numbers["confounds"] = {
            metric: {lake: _paired(evidence, lake, "sarsa", "q_learning", metric)
                     for lake in ("4x4", "10x10")} for metric in CONFOUNDS}
        details.append("exploration confound, SARSA − Q-learning: " + "; ".join(
            f"{label}: 4x4 {points_text(numbers['confounds'][m]['4x4'])}, 10x10 "
            f"{points_text(numbers['confounds'][m]['10x10'])}" for m, label in CONFOUNDS.items()))
    parts: list[tuple[str, bool | None]]
    parts = [("Monte Carlo's ratio of reaching is below SARSA's and Q-learning's on both lakes "
              "(paired intervals below 0)", bool(worst)),
             ("SARSA and Q-learning are similar on 4x4 (within 2 points or the paired "
              "interval holds 0)", bool(similar)),
             ("SARSA's ratio of reaching beats Q-learning's on 10x10 (paired interval above 0)",
              bool(beats))]
    return Claim(3, text, _verdict(parts), parts, numbers, details)


def _mean_only(values) -> tuple[float, float, float]:
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    return (float(x.mean()) if x.size else math.nan), math.nan, math.nan


def claim_4(evidence: Evidence, text: str) -> Claim:
    """Reshaping the reward and taking only valid actions improve performance and efficiency in
    most cases.

    A comparison is one (algorithm, lake, variant, metric): the variant environment against the
    original, seed k against seed k (:func:`~frozenlab.report.claim_stats.paired_comparisons`),
    on the ratio of reaching (performance) and on the episodes to a correct policy (efficiency;
    a run that never finds one counts as its training length). It is a significant improvement
    or worsening when its paired bootstrap p-value, Holm-corrected over all the comparisons
    (family-wise 5%), is below 0.05. Parts: more than half of the comparisons improve
    significantly; none is significantly worse. Beside them: the paired probability of
    improvement across the comparisons (:func:`~frozenlab.report.claim_stats.
    paired_improvement`) and the count of comparisons that improve in the mean alone. With too
    few seeds for any comparison to be significant after the correction (4 seeds: the smallest
    sign-flip p-value is 0.125) the verdict is ``no data``, and says why."""
    r = evidence.results
    algorithms, lakes, envs = (r[c].to_numpy(dtype=object)
                               for c in ("algorithm", "lake", "environment"))
    measures: dict[str, np.ndarray] = {}  # each metric of every row, read when first needed
    pairs = {(a, lk) for a, lk in zip(algorithms, lakes, strict=True)
             if not (pd.isna(a) or pd.isna(lk))}
    cases, seeds = [], r[["seed"]]
    for algorithm, lake in sorted(pairs):  # the order of a sorted groupby
        cell = (algorithms == algorithm) & (lakes == lake)
        base = np.flatnonzero(cell & (envs == "original"))
        if not base.size:
            continue
        for variant in ("reshaped", "valid"):
            rows = np.flatnonzero(cell & (envs == variant))
            if not rows.size:
                continue
            _, (pv, pb) = matched([seeds.iloc[rows], seeds.iloc[base]], ("seed",))
            for metric, better in (("ratio_reaching", 1), ("episodes_to_correct", -1)):
                if metric not in measures:
                    measures[metric] = _efficiency(r, metric)
                a, b = measures[metric][rows[pv]], measures[metric][base[pb]]
                cases.append({"algorithm": algorithm, "lake": lake, "variant": variant,
                              "metric": metric, "better": better,
                              "variant_mean": float(np.nanmean(a)) if a.size else math.nan,
                              "original_mean": float(np.nanmean(b)) if b.size else math.nan,
                              "a": a, "b": b})
    if not cases:
        return Claim(4, text, NO_DATA, [("an environment variant ran beside the original",
                                         None)])
    chance = paired_improvement(cases)
    tested = paired_comparisons(cases)
    for c in tested:
        c["improved"] = c["outcome"] == "improved"
    count = Counter(c["outcome"] for c in tested)
    total = len(tested)
    improved, worse = count["improved"], count["worse"]
    in_mean = sum(bool(c["mean"] * c["better"] > 0) for c in tested)
    numbers = {"comparisons": total, "improved": improved, "worse": worse,
               "not_significant": count["not significant"], "no_data": count["no data"],
               "share_improved": improved / total, "improved_in_mean": in_mean,
               "correction": f"Holm, family-wise {ALPHA:g} over the {total} comparisons",
               "probability_of_improvement": chance, "cases": tested}
    details = [f"{improved} of {total} comparisons improve significantly on the original "
               f"environment, {worse} significantly worse, {count['not significant']} "
               f"not significant (paired by seed, Holm-corrected over the {total} at "
               f"family-wise {ALPHA:g}; {in_mean} improve in the mean); performance = ratio "
               f"of reaching, efficiency = episodes to a correct policy (a run that never "
               f"finds one counts as its training length)",
               f"paired probability of improvement (a variant's seed beats the original's, "
               f"ties one half), averaged over the {chance['tasks']} comparisons: "
               f"{_pct(chance['mean'])} [{_pct(chance['low'])}, {_pct(chance['high'])}]"]
    for variant in ("reshaped", "valid"):
        mine = Counter(c["outcome"] for c in tested if c["variant"] == variant)
        if mine:
            details.append(f"{variant}: {mine['improved']} of {mine.total()} improve "
                           f"significantly, {mine['worse']} significantly worse")
    details += [f"significantly worse: {LABELS.get(c['algorithm'], c['algorithm'])} on "
                f"{c['lake']} {c['variant']}, {c['metric']}" for c in tested
                if c["outcome"] == "worse"]
    floor = min(sign_flip_floor(c["n"]) for c in tested)
    numbers["smallest_p"] = floor
    parts: list[tuple[str, bool | None]]
    if total * floor >= ALPHA:  # too few seeds: no comparison can be significant
        details.append(f"too few paired seeds to test: with {max(c['n'] for c in tested)} the "
                       f"smallest p-value is {floor:.3g}, {total * floor:.3g} after Holm's "
                       f"correction over {total}")
        parts = [("enough paired seeds for a comparison to be significant after Holm's "
                  "correction", None)]
        return Claim(4, text, NO_DATA, parts, numbers, details)
    parts = [("more than half of the comparisons improve significantly (paired, Holm)",
              improved > 0.5 * total),
             ("no comparison is significantly worse (paired, Holm)", worse == 0)]
    return Claim(4, text, _verdict(parts), parts, numbers, details)


def _efficiency(rows: pd.DataFrame, metric: str) -> np.ndarray:
    values = pd.to_numeric(rows[metric], errors="coerce").to_numpy(dtype=float)
    if metric == "episodes_to_correct":  # censored: never = the whole training
        episodes = pd.to_numeric(rows["episodes"], errors="coerce").to_numpy(dtype=float)
        values = np.where(np.isfinite(values), values, episodes)
    return values


def claim_5(evidence: Evidence, text: str) -> Claim:
    """On the original 10x10 lake Monte Carlo finds no correct policy unless the reward is
    reshaped or only valid actions are taken."""
    share = {}
    for env in ("original", "reshaped", "valid"):
        rows = evidence.rows("mc", "10x10", env)
        if rows.empty:
            return Claim(5, text, NO_DATA, [(f"Monte Carlo ran on 10x10 {env}", None)])
        share[env] = (float(flags(rows["found_correct"]).mean()), len(rows))
    numbers = {env: {"share_found_correct": s, "seeds": n} for env, (s, n) in share.items()}
    details = [", ".join(f"{env}: {round(s * n)}/{n} seeds found a correct policy"
                         for env, (s, n) in share.items())]
    parts: list[tuple[str, bool | None]]
    parts = [("no seed finds a correct policy on the original 10x10 lake",
              share["original"][0] == 0.0),
             ("most seeds do with the reshaped reward", share["reshaped"][0] > 0.5),
             ("most seeds do with valid actions only", share["valid"][0] > 0.5)]
    # a setting that learns nothing gives the first part (its premise)
    return Claim(5, text, _verdict(parts, trivial=(0,)), parts, numbers, details)


CLAIM_CHECKS = (claim_1, claim_2, claim_3, claim_4, claim_5)
