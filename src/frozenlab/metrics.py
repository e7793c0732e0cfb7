"""Metrics, defined once (DESIGN.md "Metrics, defined once"): small pure functions over the
per-episode arrays of a trace, and aggregation over seeds with bootstrap intervals.

Outcome codes: 0 step limit (timeout), 1 goal, 2 hole. Episode counts are 1-based: "episodes to
correct policy = 1250" means the greedy policy was correct after episode 1250 and every later one.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "outcome_ratios",
    "first_success",
    "episodes_until_always",
    "bootstrap_ci",
    "aggregate",
    "TIMEOUT",
    "GOAL",
    "HOLE",
]

TIMEOUT, GOAL, HOLE = 0, 1, 2


def outcome_ratios(outcomes: np.ndarray) -> dict[str, float]:
    """Share of episodes that reached the goal, fell in a hole, or hit the step limit."""
    outcomes = np.asarray(outcomes)
    n = outcomes.size
    if n == 0:
        return {"ratio_reaching": math.nan, "ratio_falling": math.nan, "ratio_timeout": math.nan}
    counts = np.bincount(outcomes.astype(np.int64), minlength=3)
    return {
        "ratio_reaching": counts[GOAL] / n,
        "ratio_falling": counts[HOLE] / n,
        "ratio_timeout": counts[TIMEOUT] / n,
    }


def first_success(outcomes: np.ndarray) -> int | None:
    """The 1-based number of the first episode that reached the goal, or None."""
    hits = np.flatnonzero(np.asarray(outcomes) == GOAL)
    return int(hits[0]) + 1 if hits.size else None


def episodes_until_always(ok: np.ndarray) -> int | None:
    """The smallest episode count k such that ``ok`` holds after episode k and after every later
    episode, to the end (1-based); None if it does not hold after the last episode."""
    ok = np.asarray(ok, dtype=bool)
    if ok.size == 0 or not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return int(bad[-1]) + 2 if bad.size else 1


def bootstrap_ci(values, confidence: float = 0.95, n_boot: int = 10_000,
                 seed: int = 0) -> tuple[float, float, float]:
    """Mean and percentile-bootstrap interval of the mean (NaN entries dropped).

    Returns (mean, low, high); all NaN if nothing is left. With one value the interval is that
    value. The resampling generator is seeded so tables are reproducible.
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    if x.size == 1 or np.all(x == x[0]):
        return mean, mean, mean
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(n_boot, x.size))
    means = x[idx].mean(axis=1)
    alpha = (1.0 - confidence) / 2
    lo, hi = np.quantile(means, [alpha, 1.0 - alpha])
    return mean, float(lo), float(hi)


def aggregate(values, confidence: float = 0.95) -> dict[str, float]:
    """Mean, bootstrap interval and count of the finite values among ``values`` (None → NaN)."""
    arr = np.array([math.nan if v is None else v for v in values], dtype=float)
    mean, lo, hi = bootstrap_ci(arr, confidence)
    return {"mean": mean, "low": lo, "high": hi, "n": int(np.isfinite(arr).sum()),
            "of": int(arr.size)}
