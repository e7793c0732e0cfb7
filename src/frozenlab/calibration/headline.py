"""The headline of a comparison with a target's single runs (the ME5406 report's Tables 1-6),
with its null: how many of the target's informative numbers lie within the middle 95% of our
single runs, and how many would if the target's numbers *were* single runs of our settings.

- :func:`report_numbers`: the numbers compared, each counted once. Per row of the target that
  the results have: the ratio of reaching (the ratio of falling is its complement, ours
  falling + cut, so it is the same number and is not counted again), the episode number (our
  ``episodes_to_plateau``) and the episode length (our final greedy path), the last set apart
  as *trivial* where it equals the lake's shortest path (any converged policy gives it).
- :func:`mark`: one number's row of ``per_number``: our middle 95% of single runs
  (``low``, ``high``, ``width``), the target's mid-rank percentile among our seeds (``pit``),
  whether it lies within our single runs (``within_runs``) and inside the 95% bootstrap
  interval of our mean (``inside_ci``), and three marks: ``free`` (a setting that learns
  nothing gives it too: a ratio of reaching of 0, an episode number or length of never),
  ``untestable`` (an episode number beyond our training length: our runs cannot show it; never
  counted as a miss) and ``vacuous`` (a match whose middle 95% spans more than
  :data:`VACUOUS_SHARE` of the possible range: half of training for an episode number, half of
  [0, 1] for a ratio).
- :func:`null_counts`: the count over pseudo-reports: each row of the target independently
  takes one of our seeds (all its numbers together), printed as the target prints that number
  (its decimals, truncated; an episode number to a grain), and is counted against the other
  n - 1 seeds by the same code.
- :func:`headline`: the ``headline`` object of ``measurements.json``; :func:`sentence`, its line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..calibration_target import EPISODE_NUMBER, Target
from ..metrics import RUNS_SHARE, bootstrap_ci, within_interval, within_runs
from ..study.groups import gated_values

__all__ = ["VACUOUS_SHARE", "DRAWS", "GRAIN", "GRAINS", "Number", "report_numbers", "mark",
           "printed", "null_counts", "pit", "uniformity", "headline", "sentence"]

#: A match whose middle 95% of single runs spans more than this share of the possible range
#: is vacuous: nearly any number would match it.
VACUOUS_SHARE = 0.5
#: Pseudo-reports drawn for the null, and their seed.
DRAWS = 2000
NULL_SEED = 25
#: The grain the target's episode numbers are printed to (it reads them off plots: 900, 1000,
#: 1250, 1500, 1700, 2000, 75000), and the grains of the sensitivity.
GRAIN = 50
GRAINS = (50, 100, 250)
#: The metric of each kind of number, and how the per-number rows name it.
METRICS = {"ratio_reaching": "ratio of reaching (falling its complement)",
           EPISODE_NUMBER: "episode number", "final_path_length": "episode length"}


@dataclass(frozen=True)
class Number:
    """One target number and our seeds' values of it (NaN: a seed that never has one)."""

    algorithm: str
    lake: str
    environment: str
    metric: str
    report: float | None            # None: the target says never
    values: np.ndarray              # per seed, seeds in order
    episodes: int                   # our training length (the largest in the cell)
    decimals: int                   # the target's printed decimals (of a percentage)
    trivial: bool                   # an episode length equal to the shortest path


def _decimals(share: float) -> int:
    """The decimals of a share printed as a percentage: 0.83518 → 83.518% → 3."""
    text = f"{round(100 * share, 6):.6f}".rstrip("0").rstrip(".")
    return len(text.split(".")[1]) if "." in text else 0


def report_numbers(results: pd.DataFrame, target: Target) -> list[Number]:
    """Every target number the results can be compared with, in the target's order (algorithm,
    lake, environment, then reaching, episode number, length); rows of ``results`` are our
    runs (one setting per cell, as the report's tables show)."""
    out = []
    for algorithm, lakes in target.tables.items():
        for lake, envs in lakes.items():
            for env, row in envs.items():
                cell = results[(results["algorithm"] == algorithm) & (results["lake"] == lake)
                               & (results["environment"] == env)].sort_values("seed")
                if cell.empty:
                    continue
                episodes = int(pd.to_numeric(cell["episodes"]).max())
                shortest = (pd.to_numeric(cell["shortest_path_length"], errors="coerce")
                            .dropna().unique() if "shortest_path_length" in cell else [])
                for metric in METRICS:
                    value = row.get(metric)
                    report = None if value is None or (isinstance(value, float)
                                                       and math.isnan(value)) else float(value)
                    column = metric
                    if metric == EPISODE_NUMBER and (metric not in cell or (
                            "plateau_window" in cell and cell["plateau_window"].isna().all())):
                        column = "episodes_to_stable"  # runs stored without the plateau
                    values = gated_values(cell, column)
                    trivial = bool(metric == "final_path_length" and report is not None
                                   and len(shortest) == 1 and report == float(shortest[0]))
                    out.append(Number(algorithm, lake, env, metric, report, values, episodes,
                                      _decimals(report) if metric.startswith("ratio")
                                      and report is not None else 0, trivial))
    return out


def pit(report: float | None, values: np.ndarray) -> float:
    """The target's mid-rank percentile among our n seeds, as the rank of one more run among
    n + 1: (#below + #equal / 2 + 1/2) / (n + 1), a never (None, NaN) ranking above every
    number. In (0, 1), and uniform there (on its n + 1 steps) when the target's number is one
    more of our runs."""
    x = np.where(np.isnan(values), math.inf, values)
    t = math.inf if report is None else report
    if math.isfinite(t):
        below, equal = np.sum(x < t), np.sum(x == t)
    else:
        below = np.sum(np.isfinite(x))
        equal = x.size - below
    return float((below + 0.5 * equal + 0.5) / (x.size + 1))


def _middle(values: np.ndarray) -> tuple[float | None, float | None]:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return None, None
    tail = 100 * (1 - RUNS_SHARE) / 2
    low, high = np.percentile(finite, [tail, 100 - tail])
    return float(low), float(high)


def _inside_ci(report: float | None, values: np.ndarray) -> bool:
    mean, low, high = bootstrap_ci(values)
    if report is None:
        _, share_low, _ = bootstrap_ci(np.isfinite(values).astype(float))
        return within_interval(None, low, high, share_low=share_low,
                               count=int(np.isfinite(values).sum()))
    return within_interval(report, low, high)


def _free(number: Number) -> bool:
    """Whether a setting that learns nothing gives this number too: reaching 0, never."""
    if number.metric == "ratio_reaching":
        return number.report == 0.0
    return number.report is None


def mark(number: Number) -> dict:
    """The ``per_number`` row of ``number`` (see the module docstring)."""
    low, high = _middle(number.values)
    width = None if low is None or high is None else high - low
    untestable = bool(number.metric == EPISODE_NUMBER and number.report is not None
                      and number.report > number.episodes)
    runs = within_runs(number.report, number.values)
    span = number.episodes if number.metric == EPISODE_NUMBER else (
        1.0 if number.metric.startswith("ratio") else None)
    vacuous = bool(runs and span is not None and width is not None
                   and width > VACUOUS_SHARE * span)
    return {"algorithm": number.algorithm, "lake": number.lake,
            "environment": number.environment, "metric": number.metric,
            "report": number.report, "low": low, "high": high, "width": width,
            "pit": pit(number.report, number.values), "within_runs": bool(runs),
            "inside_ci": bool(_inside_ci(number.report, number.values)),
            "free": bool(runs and _free(number)), "untestable": untestable,
            "vacuous": vacuous, "trivial": number.trivial, "seeds": int(number.values.size),
            "episodes": number.episodes}


def printed(value: float, number: Number, grain: int = GRAIN) -> float | None:
    """``value`` (one of our seeds') as the target prints ``number``: a ratio truncated to the
    target's decimals of a percentage, an episode number to the nearest ``grain``, a length as
    it is; NaN (never) as None."""
    if math.isnan(value):
        return None
    if number.metric.startswith("ratio"):
        scale = 10 ** number.decimals
        return math.floor(round(100 * value * scale, 9)) / scale / 100
    if number.metric == EPISODE_NUMBER:
        return float(max(grain, grain * round(value / grain)))
    return value


def null_counts(numbers: list[Number], draws: int = DRAWS, seed: int = NULL_SEED,
                grain: int = GRAIN, ci: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The counts ``within_runs`` and ``inside_ci`` of ``draws`` pseudo-reports over
    ``numbers`` (see the module docstring): each row takes one seed j of ours (the same j for
    all its numbers), its numbers printed as the target prints them, each counted against our
    other n - 1 seeds. The matrix of (number, j) marks is computed once; the draws pick a j per
    row. ``ci=False`` leaves the ``inside_ci`` counts at 0 (its bootstraps are the cost)."""
    rows: dict[tuple[str, str, str], list[int]] = {}
    for i, n in enumerate(numbers):
        rows.setdefault((n.algorithm, n.lake, n.environment), []).append(i)
    marks_runs, marks_ci = [], []
    for n in numbers:
        seeds = n.values.size
        runs = np.zeros(seeds, dtype=bool)
        ci_marks = np.zeros(seeds, dtype=bool)
        for j in range(seeds):
            others = np.delete(n.values, j)
            value = printed(float(n.values[j]), n, grain)
            runs[j] = within_runs(value, others)
            ci_marks[j] = ci and _inside_ci(value, others)
        marks_runs.append(runs)
        marks_ci.append(ci_marks)
    rng = np.random.default_rng(seed)
    total_runs = np.zeros(draws, dtype=np.int64)
    total_ci = np.zeros(draws, dtype=np.int64)
    for members in rows.values():
        seeds = numbers[members[0]].values.size
        pick = rng.integers(0, seeds, size=draws)
        for i in members:
            total_runs += marks_runs[i][pick]
            total_ci += marks_ci[i][pick]
    return total_runs, total_ci


def uniformity(pits: list[float], seed: int = NULL_SEED) -> dict:
    """An Anderson–Darling test of the PITs against the uniform distribution on [0, 1]
    (:func:`scipy.stats.goodness_of_fit`, its p-value by Monte Carlo): under the null, the
    target's numbers are single runs of ours and their PITs are uniform (up to the grain of n
    seeds). None of both with fewer than two PITs."""
    if len(pits) < 2:
        return {"test": "Anderson-Darling, uniform on [0, 1]", "statistic": None,
                "p_value": None, "numbers": len(pits)}
    from scipy import stats

    result = stats.goodness_of_fit(stats.uniform, np.asarray(pits, dtype=float),
                                   known_params={"loc": 0.0, "scale": 1.0}, statistic="ad",
                                   n_mc_samples=2000, rng=np.random.default_rng(seed))
    return {"test": "Anderson-Darling, uniform on [0, 1]",
            "statistic": float(result.statistic), "p_value": float(result.pvalue),
            "numbers": len(pits)}


def _summary(counts: np.ndarray, observed: int) -> dict:
    return {"mean": float(counts.mean()), "low": float(np.percentile(counts, 2.5)),
            "high": float(np.percentile(counts, 97.5)),
            "p_value": float(np.mean(counts <= observed)), "draws": int(counts.size)}


def headline(results: pd.DataFrame, target: Target, *, draws: int = DRAWS,
             baseline: dict | None = None) -> dict:
    """The ``headline`` object of ``measurements.json`` for ``results`` (our runs, one setting
    per cell) against ``target``. ``baseline``: the calibration's baseline and ceiling, if
    any, passed through with where they were counted."""
    numbers = report_numbers(results, target)
    rows = [mark(n) for n in numbers]
    informative = [r for r in rows if not r["trivial"]]
    testable = [r for r in informative if not r["untestable"]]
    # the numbers counted: informative (not trivial) and testable
    counted = [n for n, r in zip(numbers, rows, strict=True)
               if not r["trivial"] and not r["untestable"]]
    runs = sum(r["within_runs"] for r in testable)
    ci = sum(r["inside_ci"] for r in testable)
    free = [r for r in testable if r["free"]]
    vacuous = [r for r in testable if r["vacuous"] and not r["free"]]
    null_runs, null_ci = null_counts(counted, draws)
    sensitivity = {str(g): _summary(null_runs if g == GRAIN else
                                    null_counts(counted, draws, grain=g, ci=False)[0], runs)
                   for g in GRAINS}
    pits = [r["pit"] for r in testable]

    def named(r: dict) -> dict:
        return {k: r[k] for k in ("algorithm", "lake", "environment", "metric", "report")}

    return {
        "numbers": {"informative": len(informative), "testable": len(testable),
                    "untestable": len(informative) - len(testable),
                    "trivial": len(rows) - len(informative),
                    "counted_once": "the ratio of falling is the complement of the ratio of "
                                    "reaching (ours: falling + cut) and is not counted again"},
        "within_runs": runs, "inside_ci": ci,
        "free": {"count": len(free), "numbers": [named(r) for r in free],
                 "within_runs_without": runs - len(free)},
        "vacuous": {"count": len(vacuous), "share": VACUOUS_SHARE,
                    "numbers": [named(r) for r in vacuous],
                    "within_runs_without": runs - len(free) - len(vacuous)},
        "untestable": [named(r) for r in informative if r["untestable"]],
        "trivial_within_runs": sum(r["within_runs"] for r in rows if r["trivial"]),
        "null_within_runs": {**_summary(null_runs, runs), "grain": GRAIN,
                             "grains": sensitivity},
        "null_inside_ci": _summary(null_ci, ci),
        "pit": {"uniformity": uniformity(pits),
                "histogram": np.histogram(pits, bins=10, range=(0, 1))[0].tolist()},
        "baseline": baseline,
        "per_number": rows,
    }


def _as_low(null: dict) -> str:
    """How often a pseudo-report counts this low or lower: its p-value in words."""
    k = round(null["p_value"] * null["draws"])
    if k == 0:
        return f"no pseudo-report of {null['draws']:,} counts this few, p < {1 / null['draws']:.4f}"
    return (f"{k:,} of {null['draws']:,} pseudo-reports count this few or fewer, "
            f"p = {null['p_value']:.3f}")


def sentence(h: dict) -> str:
    """The headline's line: the count with its null beside it."""
    n = h["numbers"]
    null = h["null_within_runs"]
    text = (f"{h['within_runs']} of {n['testable']} informative report numbers lie within the "
            f"middle 95% of our single runs ({h['free']['within_runs_without']} without the "
            f"{h['free']['count']} that a setting learning nothing also matches); if the "
            f"report's numbers were single runs of our settings, {null['mean']:.1f} would "
            f"(95%: {null['low']:.0f} to {null['high']:.0f}; {_as_low(null)}).")
    if n["untestable"]:
        text += (f" {n['untestable']} more cannot be tested: episode numbers beyond our "
                 "training length.")
    return text
