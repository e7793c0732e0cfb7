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
    "first_episode",
    "episodes_to_stable",
    "episodes_to_plateau",
    "plateau_share",
    "falls_change_point",
    "share_reaching_late",
    "STABLE_WINDOW",
    "STABLE_LEVEL",
    "PLATEAU_WINDOW",
    "PLATEAU_LEVEL",
    "LATE_SHARE",
    "share_correct_late",
    "paired_difference",
    "holm",
    "bootstrap_ci",
    "bootstrap_band",
    "bootstrap_diff_ci",
    "aggregate",
    "within_interval",
    "within_runs",
    "runs_score",
    "runs_scores",
    "RUNS_SHARE",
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
#: The middle share of our single runs that :func:`within_runs` asks a number to lie in.
RUNS_SHARE = 0.95
#: The old behavioural reading of the report's "episode number" (:func:`episodes_to_stable`, a
#: last passage): the window of episodes over which the share of reaching is taken, and the
#: fixed share it must keep to the end of training. Kept so that stored studies stay right;
#: the report now reads :func:`episodes_to_plateau` (docs/design.md, "Metrics").
STABLE_WINDOW = 100
STABLE_LEVEL = 0.8
#: The report's "episode number" as the onset of a plateau (:func:`episodes_to_plateau`): the
#: window W of the moving share of reaching (the smoothing of a training plot read by eye; a
#: window of 100 has a binomial standard error of at most 5 points), the share q' of the run's
#: plateau it must reach (90%: the rise time's usual upper mark), and the last episodes the
#: plateau is taken over: max(10% of training, 500), at most all of it.
PLATEAU_WINDOW = 100
PLATEAU_LEVEL = 0.9
PLATEAU_SHARE = 0.1
PLATEAU_MIN_EPISODES = 500
#: Below this plateau a run reads "never": it has learned nothing to reach a plateau of.
PLATEAU_FLOOR = 0.05
#: The share of the last episodes of training that :func:`share_reaching_late` reads.
LATE_SHARE = 0.1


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


def first_episode(ok: np.ndarray) -> int | None:
    """The 1-based number of the first episode after which ``ok`` held, or None if it never
    did: with ``ok`` :func:`greedy_correct`, the first episode after which the greedy policy was
    correct (``first_correct``), whatever came later."""
    hits = np.flatnonzero(np.asarray(ok, dtype=bool))
    return int(hits[0]) + 1 if hits.size else None


def _check_window(window) -> int:
    """A window of episodes, checked: a whole number >= 1."""
    if isinstance(window, bool) or not isinstance(window, int | np.integer) or window < 1:
        raise ValueError(f"window: expected a whole number of episodes >= 1, got {window!r}")
    return int(window)


def _window_counts(reached: np.ndarray, window: int) -> np.ndarray:
    """Episodes that reached the goal in each window of ``window`` episodes, the windows ending
    at episodes ``window`` .. n (1-based)."""
    counts = np.concatenate(([0], np.cumsum(reached, dtype=np.int64)))
    return counts[window:] - counts[:-window]


def episodes_to_stable(outcomes: np.ndarray, window: int = STABLE_WINDOW,
                       level: float = STABLE_LEVEL) -> int | None:
    """The report's behavioural reading of its "episode number": the smallest episode count
    ``e >= window`` (1-based) such that for every episode ``i >= e`` the share of episodes
    ``i - window + 1 .. i`` that reached the goal is at least ``level``; None (never) when the
    last window falls short, or training has fewer than ``window`` episodes. Raises
    ``ValueError`` for a window < 1 or a level outside [0, 1]."""
    window = _check_window(window)
    if not 0.0 <= float(level) <= 1.0:
        raise ValueError(f"level: expected a share from 0 to 1, got {level!r}")
    reached = np.asarray(outcomes).ravel() == GOAL
    if reached.size < window:
        return None
    in_window = _window_counts(reached, window)
    need = math.ceil(float(level) * window - ROUNDING * window)  # reached episodes a window needs
    short = np.flatnonzero(in_window < need)
    if short.size == 0:
        return window
    if short[-1] == in_window.size - 1:
        return None
    return window + int(short[-1]) + 1


def plateau_share(outcomes: np.ndarray) -> float | None:
    """A run's plateau: the share of reaching over its last max(10% of training, 500) episodes
    (:data:`PLATEAU_SHARE`, :data:`PLATEAU_MIN_EPISODES`; all of them when training is shorter);
    None with no episodes."""
    return _plateau(np.asarray(outcomes).ravel() == GOAL)


def _plateau(reached: np.ndarray) -> float | None:
    if reached.size == 0:
        return None
    k = min(reached.size, max(PLATEAU_MIN_EPISODES, math.ceil(PLATEAU_SHARE * reached.size)))
    return float(np.mean(reached[-k:]))


def episodes_to_plateau(outcomes: np.ndarray, window: int = PLATEAU_WINDOW,
                        level: float = PLATEAU_LEVEL) -> int | None:
    """The report's "episode number" as the onset of a plateau ("the number of falls
    stabilizes at about 1500"): the first episode count ``e >= window`` (1-based) at which the
    share of reaching over episodes ``e - window + 1 .. e`` reaches ``level`` × the run's
    plateau (:func:`plateau_share`). None (never) when the plateau is below
    :data:`PLATEAU_FLOOR` (a run that learns nothing) or training has fewer than ``window``
    episodes. Unlike :func:`episodes_to_stable`, a first passage: training longer does not move
    it unless it moves the plateau. Raises ``ValueError`` for a window < 1 or a level outside
    (0, 1]."""
    window = _check_window(window)
    if not 0.0 < float(level) <= 1.0:
        raise ValueError(f"level: expected a share above 0, at most 1, got {level!r}")
    reached = np.asarray(outcomes).ravel() == GOAL
    plateau = _plateau(reached)
    if reached.size < window or plateau is None or plateau < PLATEAU_FLOOR:
        return None
    in_window = _window_counts(reached, window)
    need = float(level) * plateau * window - ROUNDING * window
    hits = np.flatnonzero(in_window >= need)
    return window + int(hits[0]) if hits.size else None


def falls_change_point(outcomes: np.ndarray) -> int | None:
    """The single change point of the cumulative-falls curve: the episode k (1-based) where the
    curve lies farthest above its chord from (0, 0) to (n, falls), the kink a reader sees when
    falls become rare; the maximum-likelihood change point of a shift in the falling rate
    (CUSUM). None with no falls, or when the curve never rises above its chord (no fall rate
    that drops)."""
    fell = np.asarray(outcomes).ravel() == FAIL
    n = fell.size
    if n == 0 or not fell.any():
        return None
    cum = np.cumsum(fell, dtype=np.float64)
    k = np.arange(1, n + 1, dtype=np.float64)
    gap = cum - k * (cum[-1] / n)
    best = int(np.argmax(gap))
    return best + 1 if gap[best] > 0 else None


def share_reaching_late(outcomes: np.ndarray, share: float = LATE_SHARE) -> float | None:
    """The share of reaching over the last ``share`` of training's episodes (at least one
    episode; None with none): what the behaviour policy does once ε has decayed, beside the
    ratio of reaching over all of training."""
    outcomes = np.asarray(outcomes).ravel()
    if outcomes.size == 0:
        return None
    k = max(1, int(round(share * outcomes.size)))
    return float(np.mean(outcomes[-k:] == GOAL))


def share_correct_late(ok: np.ndarray) -> float | None:
    """The share of the last half of training (episodes ``n // 2 + 1`` to ``n``) after which
    ``ok`` held (the greedy policy was correct); None with no episodes. Beside the episodes to a
    correct policy it says how settled that policy was: a run whose policy flips until the end
    has a late episode number *and* a share well below 1, one that settled early has 1."""
    ok = np.asarray(ok, dtype=bool)
    if ok.size == 0:
        return None
    return float(ok[ok.size // 2:].mean())


#: The metrics a run may lack, each with the summary flag that gates it (None: no gate, a
#: missing value is the run's own "never"). Episodes to correct, the final path length and
#: episodes to optimal are kept only for the runs whose final greedy policy is correct
#: (optimal): on a slippery lake a policy that falls has a finite expected length too. The
#: report's tables and ``frozenlab results`` both read them so.
CONDITIONAL = {"episodes_to_correct": "found_correct", "final_path_length": "found_correct",
               "episodes_to_optimal": "found_optimal", "first_success": None,
               "episodes_to_stable": None, "episodes_to_plateau": None,
               "falls_change_point": None, "first_correct": None}

#: Decimals a percentage of the optimum keeps: the policy's own solve and the optimum's differ
#: in about the 12th digit when the policy is optimal, and 100.00000000286694 is meant as 100.
PERCENT_DECIMALS = 9


def percent_of(value: float, best: float) -> float | None:
    """``value`` as a percentage of ``best`` (the success probability or the value of a policy
    against the optimum's), rounded to :data:`PERCENT_DECIMALS` decimals; None unless ``best``
    is positive."""
    return round(100.0 * value / best, PERCENT_DECIMALS) if best > 0 else None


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


def paired_difference(a, b, confidence: float = 0.95, n_boot: int = 10_000,
                      seed: int = 0) -> dict[str, float | int]:
    """The mean of the paired differences ``a[k] - b[k]`` (seed k against seed k; pairs with a
    NaN on either side dropped), its percentile-bootstrap interval (pairs resampled together,
    :func:`bootstrap_ci` of the differences) and a two-sided bootstrap p-value of "no
    difference": ``p = min(1, 2 * min(share of resampled means <= 0, share >= 0))``, so that
    the interval excludes 0 about when ``p < 1 - confidence``. Returns ``mean``, ``low``,
    ``high``, ``p`` and ``n`` (pairs); all NaN with no pair, ``p`` 1 when every difference is
    0 and 0 when every difference is the same nonzero number."""
    a = np.asarray(a, dtype=float).ravel()
    b = np.asarray(b, dtype=float).ravel()
    if a.shape != b.shape:
        raise ValueError(f"a, b: expected paired samples of one length, got {a.size} and "
                         f"{b.size}")
    d = (a - b)[np.isfinite(a) & np.isfinite(b)]
    if d.size == 0:
        return {"mean": math.nan, "low": math.nan, "high": math.nan, "p": math.nan, "n": 0}
    mean, low, high = bootstrap_ci(d, confidence, n_boot, seed)
    if np.all(d == d[0]):
        p = 1.0 if d[0] == 0 else 0.0
    else:
        boot = _resampled_means(d, n_boot, seed)
        p = min(1.0, 2.0 * min(float(np.mean(boot <= 0)), float(np.mean(boot >= 0))))
    return {"mean": mean, "low": low, "high": high, "p": p, "n": int(d.size)}


def holm(pvalues, alpha: float = 0.05) -> tuple[list[float], list[bool]]:
    """Holm's step-down correction for many tests at once (family-wise error ``alpha``): the
    adjusted p-values, ``min(1, max over j <= i of (m - j) * p_(j))`` in sorted order, and which
    tests are rejected (adjusted p < ``alpha``), both in the input's order. A NaN p-value is
    never rejected and does not count among the m tests."""
    p = np.asarray(pvalues, dtype=float).ravel()
    adjusted = np.full(p.shape, math.nan)
    ok = np.flatnonzero(np.isfinite(p))
    m = ok.size
    if m:
        order = ok[np.argsort(p[ok], kind="stable")]
        steps = (m - np.arange(m)) * p[order]
        adjusted[order] = np.minimum(1.0, np.maximum.accumulate(steps))
    rejected = [bool(math.isfinite(x) and x < alpha) for x in adjusted]
    return [float(x) for x in adjusted], rejected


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


def within_runs(value: float | None, values) -> bool:
    """Whether a single run's number from elsewhere (the report's) looks like one of our single
    runs: it lies between the 2.5th and 97.5th percentiles (:data:`RUNS_SHARE`; numpy's linear
    interpolation) of our seeds' ``values``, NaN entries (seeds without a value) left out; a
    ``value`` None (never) when at least one of our seeds has no value either. False when no
    seed has a value and ``value`` is a number."""
    values = np.asarray(values, dtype=float).ravel()
    finite = values[np.isfinite(values)]
    if value is None:
        return bool(finite.size < values.size)
    if finite.size == 0:
        return False
    tail = 100 * (1 - RUNS_SHARE) / 2
    low, high = np.percentile(finite, [tail, 100 - tail])
    return within_interval(value, float(low), float(high))


def runs_score(value: float | None, values) -> float:
    """Where a number from elsewhere falls among our single runs, in one unit for every metric:
    ``|2p - 1|`` with ``p`` its mid-rank percentile among our seeds' ``values``, ``p = (#below
    + #equal / 2) / n``. 0: at the median of our runs; 1: beyond all of them. Never (``value``
    None, or a NaN among ``values``: a seed without a value) ranks above every number, so a
    ``value`` None scores the share of seeds that *did* find one. NaN with no values.
    :func:`runs_scores` is the same over the last axis of an array."""
    x = np.asarray(values, dtype=float).ravel()
    return float(runs_scores(value, x)) if x.size else math.nan


def runs_scores(value: float | None, values: np.ndarray) -> np.ndarray:
    """:func:`runs_score` of ``value`` against each row of ``values`` (seeds on the last axis):
    an array of the leading shape."""
    x = np.asarray(values, dtype=float)
    x = np.where(np.isnan(x), math.inf, x)
    t = math.inf if value is None else float(value)
    if math.isnan(t):
        raise ValueError("value: expected a number, or None for never, got nan")
    if math.isfinite(t):
        slack = ROUNDING * max(1.0, abs(t))
        below = np.sum(x < t - slack, axis=-1)
        equal = np.sum(np.abs(x - t) <= slack, axis=-1)
    else:
        below = np.sum(np.isfinite(x), axis=-1)
        equal = x.shape[-1] - below
    p = (below + 0.5 * equal) / x.shape[-1]
    return np.abs(2.0 * p - 1.0)
