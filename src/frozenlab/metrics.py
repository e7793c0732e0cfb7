"""Metrics, defined once (docs/design.md, "Metrics"): small pure functions over the
per-episode arrays of a trace, and aggregation over seeds with bootstrap intervals.

Outcome codes are :mod:`frozenlab.model`'s: ``GOAL``, ``FAIL`` (a hole) and ``CONTINUE``: the
episode was *cut*, it ended without terminating. Under an ordinary step limit (``max_steps`` N)
that is an episode that ran N moves; under the report's protocol (``max_steps=None``: an episode
ends only at the goal or in a hole) it is one that the safety cap ``step_cap`` stopped (a policy
bumping into a wall). Either way it is counted, as ``ratio_cut``, never dropped: reaching +
falling + cut = 1, and reaching + falling = 1 exactly when nothing was cut. The run's summary
says which protocol it used (``max_steps``, ``step_cap``). Episode counts are 1-based: "episodes
to correct policy = 1250" means the greedy policy was correct after episode 1250 and every later
one.

Every confidence interval of the package is a seeded percentile bootstrap of a mean over seeds,
computed here: :func:`bootstrap_ci` (one metric), :func:`bootstrap_band` (a curve, pointwise) and
:func:`bootstrap_diff_ci` (the difference of two independent means). Whether another number
(the report's, a calibration target) lies in such an interval is decided once, by
:func:`within_interval`.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .model import CONTINUE, FAIL, GOAL

__all__ = [
    "outcome_ratios",
    "outcome_counts",
    "first_success",
    "episodes_until_always",
    "share_correct_late",
    "bootstrap_ci",
    "bootstrap_band",
    "bootstrap_diff_ci",
    "aggregate",
    "within_interval",
    "greedy_correct",
    "greedy_optimal",
    "CORRECT_TOLERANCE",
    "OPTIMAL_TOLERANCE",
    "ROUNDING",
]

#: On a stochastic model the greedy policy is *correct* when its success probability is within
#: this of the optimum (on a deterministic one: when it reaches the goal).
CORRECT_TOLERANCE = 0.01
#: On a stochastic model the greedy policy is *optimal* when its success probability is within
#: this of the optimum (on a deterministic one: when its path is a shortest path).
OPTIMAL_TOLERANCE = 1e-6
#: :func:`within_interval` counts a number this close (relative to ``max(1, |number|)``) to an
#: end of the interval as inside: a mean over seeds that all equal the report's 0.928 is
#: 0.9280000000000002 in floating point, and that is the report's number, not beside it.
ROUNDING = 1e-12


def outcome_counts(outcomes: np.ndarray) -> dict[str, int]:
    """Episodes that reached the goal, fell in a hole, and were cut (ended without terminating:
    the step limit, or the cap when there is no step limit)."""
    counts = np.bincount(np.asarray(outcomes).astype(np.int64).ravel(), minlength=3)
    return {"reached": int(counts[GOAL]), "fell": int(counts[FAIL]),
            "cut": int(counts[CONTINUE])}


def outcome_ratios(outcomes: np.ndarray) -> dict[str, float]:
    """Share of episodes that reached the goal (``ratio_reaching``), fell in a hole
    (``ratio_falling``) and were cut (``ratio_cut``: the step limit, or the cap under the
    report's protocol); the three sum to 1. ``ratio_timeout`` is ``ratio_cut`` again, under its
    old name (kept for stored studies and its readers): do not add it to the others."""
    n = np.asarray(outcomes).size
    if n == 0:
        return {"ratio_reaching": math.nan, "ratio_falling": math.nan, "ratio_cut": math.nan,
                "ratio_timeout": math.nan}
    counts = outcome_counts(outcomes)
    cut = counts["cut"] / n
    return {"ratio_reaching": counts["reached"] / n, "ratio_falling": counts["fell"] / n,
            "ratio_cut": cut, "ratio_timeout": cut}


def first_success(outcomes: np.ndarray) -> int | None:
    """The 1-based number of the first episode that reached the goal, or None."""
    hits = np.flatnonzero(np.asarray(outcomes) == GOAL)
    return int(hits[0]) + 1 if hits.size else None


def greedy_correct(greedy_lengths: np.ndarray, greedy_success: np.ndarray | None = None,
                   optimal_success: float = 1.0) -> np.ndarray:
    """After each episode, whether the greedy policy was *correct*: on a deterministic model
    (``greedy_success`` None) its walk from the start reached the goal (greedy length >= 0); on
    a stochastic one its exact success probability is within :data:`CORRECT_TOLERANCE` of
    ``optimal_success`` (compared in the trace's float32; a NaN, an episode not checked, is
    not correct)."""
    if greedy_success is None:
        return np.asarray(greedy_lengths) >= 0
    return np.asarray(greedy_success) >= float(optimal_success) - CORRECT_TOLERANCE


def greedy_optimal(greedy_lengths: np.ndarray, shortest: int | None,
                   greedy_success: np.ndarray | None = None,
                   optimal_success: float = 1.0) -> np.ndarray:
    """After each episode, whether the greedy policy was *optimal*: on a deterministic model its
    path is as short as the shortest path (never, if the goal cannot be reached); on a
    stochastic one its success probability is within :data:`OPTIMAL_TOLERANCE` of
    ``optimal_success``."""
    if greedy_success is None:
        lengths = np.asarray(greedy_lengths)
        return lengths == shortest if shortest is not None else np.zeros(lengths.shape, bool)
    return np.asarray(greedy_success) >= float(optimal_success) - OPTIMAL_TOLERANCE


def episodes_until_always(ok: np.ndarray) -> int | None:
    """The smallest episode count k such that ``ok`` holds after episode k and after every later
    episode, to the end (1-based); None if it does not hold after the last episode."""
    ok = np.asarray(ok, dtype=bool)
    if ok.size == 0 or not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return int(bad[-1]) + 2 if bad.size else 1


def share_correct_late(ok: np.ndarray) -> float | None:
    """The share of the last half of training (episodes ``n // 2 + 1`` to ``n``) after which
    ``ok`` held (the greedy policy was correct); None with no episodes. Beside the episodes to a
    correct policy it says how settled that policy was: a run whose policy flips until the end
    has a late episode number *and* a share well below 1, one that settled early has 1."""
    ok = np.asarray(ok, dtype=bool)
    if ok.size == 0:
        return None
    return float(ok[ok.size // 2:].mean())


def _resampled_means(x: np.ndarray, n_boot: int, rng) -> np.ndarray:
    """Means of ``n_boot`` resamples (with replacement) of the rows of ``x``: shape
    ``(n_boot,) + x.shape[1:]``. ``rng``: a generator, or a seed for a new one (an integer
    seed's draws are kept, see :func:`_first_resamples`)."""
    n = x.shape[0]
    if isinstance(rng, np.random.Generator):
        idx = rng.integers(0, n, size=(n_boot, n))
    elif isinstance(rng, int | np.integer) and not isinstance(rng, bool):
        idx = _first_resamples(n, n_boot, int(rng))
    else:
        idx = np.random.default_rng(rng).integers(0, n, size=(n_boot, n))
    return x[idx].mean(axis=1)


@functools.lru_cache(maxsize=8)
def _first_resamples(n: int, n_boot: int, seed: int) -> np.ndarray:
    """The rows of ``n_boot`` resamples of ``n`` rows, the first draw of a new generator seeded
    ``seed`` (read-only), kept: every table cell with as many seeds resamples the same rows,
    and drawing them took half of each interval's time."""
    idx = np.random.default_rng(seed).integers(0, n, size=(n_boot, n))
    idx.flags.writeable = False
    return idx


def _tails(confidence: float) -> tuple[float, float]:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: expected a number in (0, 1), got {confidence!r}")
    a = (1.0 - confidence) / 2
    return a, 1.0 - a


def bootstrap_ci(values, confidence: float = 0.95, n_boot: int = 10_000,
                 seed: int = 0) -> tuple[float, float, float]:
    """Mean and percentile-bootstrap interval of the mean (NaN entries dropped).

    Returns (mean, low, high); all NaN if nothing is left. With one value the interval is that
    value. The resampling generator is seeded so tables are reproducible.
    """
    tails = _tails(confidence)
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    if x.size == 1 or np.all(x == x[0]):
        return mean, mean, mean
    lo, hi = np.quantile(_resampled_means(x, n_boot, seed), tails)
    return mean, float(lo), float(hi)


def bootstrap_band(curves, confidence: float = 0.95, n_boot: int = 400,
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds (rows) of ``curves`` and a percentile-bootstrap band of that mean at each
    point (seeds resampled with replacement, whole rows at a time; seeded)."""
    tails = _tails(confidence)
    curves = np.asarray(curves, dtype=float)
    mean = curves.mean(axis=0)
    if curves.shape[0] < 2:
        return mean, mean.copy(), mean.copy()
    means = _resampled_means(curves, n_boot, seed)  # (n_boot, points)
    lo, hi = np.quantile(means, tails, axis=0)
    return mean, lo, hi


def bootstrap_diff_ci(a, b, confidence: float = 0.95, n_boot: int = 4000,
                      seed: int = 0) -> tuple[float, float, float]:
    """Mean of ``a`` minus mean of ``b`` (NaN entries dropped) and a percentile-bootstrap
    interval, the two samples resampled independently (seeded); all NaN if either is empty."""
    tails = _tails(confidence)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size == 0 or b.size == 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    da = _resampled_means(a, n_boot, rng)
    db = _resampled_means(b, n_boot, rng)
    lo, hi = np.quantile(da - db, tails)
    return float(a.mean() - b.mean()), float(lo), float(hi)


def aggregate(values, confidence: float = 0.95) -> dict[str, float]:
    """Mean, bootstrap interval and count of the finite values among ``values`` (None → NaN)."""
    arr = np.array([math.nan if v is None else v for v in values], dtype=float)
    mean, lo, hi = bootstrap_ci(arr, confidence)
    return {"mean": mean, "low": lo, "high": hi, "n": int(np.isfinite(arr).sum()),
            "of": int(arr.size)}


def _bound(x) -> float | None:
    """A finite float, or None for a missing bound (None or NaN)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def within_interval(value: float | None, low: float | None, high: float | None, *,
                    share_low: float | None = None, count: int | None = None) -> bool:
    """Whether a number from elsewhere (the report's, a calibration target) lies inside our
    interval ``[low, high]`` (from :func:`bootstrap_ci`): ``low <= value <= high``, up to the
    floating-point rounding of the means (:data:`ROUNDING`); False when we have no interval
    (``low`` or ``high`` None or NaN: no seed has a value).

    ``value`` None means *never* (the report's null episode number or length): it is inside when
    0 lies in the bootstrap interval of the share of seeds that have a value, whose lower end is
    ``share_low`` (``share_low <= 0``: no seed, or few enough, have one), or when ``count``, the
    number of seeds with a value, is 0. Raises ``ValueError`` for a NaN ``value`` (write None for
    never), ``low > high``, or a negative ``count``."""
    if value is not None:
        value = float(value)
        if math.isnan(value):
            raise ValueError("value: expected a number, or None for never, got nan")
    lo, hi = _bound(low), _bound(high)
    if lo is not None and hi is not None and lo > hi:
        raise ValueError(f"low, high: expected low <= high, got {lo!r} > {hi!r}")
    if count is not None and count < 0:
        raise ValueError(f"count: expected a count of seeds >= 0, got {count!r}")
    if value is None:
        s_low = _bound(share_low)
        return count == 0 or (s_low is not None and s_low <= 0.0)
    if lo is None or hi is None:
        return False
    slack = ROUNDING * max(1.0, abs(value))
    return lo - slack <= value <= hi + slack
