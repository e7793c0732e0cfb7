"""Proper scores of a report number against a setting's seeds (issue 26, item 3): how well one
setting's single runs predict a number the report printed from one run of its own.

Both scores are *strictly proper*: in expectation they are best when the predictive
distribution is the one the number was drawn from, so a setting cannot gain by spreading its
seeds wide (as ``metrics.runs_score``, |2p - 1|, which saturates at 1 beyond every seed, does).
Lower is better for both.

- :func:`crps`: the continuous ranked probability score of the seed ensemble, each seed
  convolved with N(0, τ²): E|X - y| - ½ E|X - X'| (closed form for normal mixtures; τ = 0 is
  the plain ensemble's mean |x_i - y| - ½ mean |x_i - x_j|).
- :func:`log_score`: minus the log density of a Student-t predictive, location the seeds'
  mean, scale √(s²(1 + 1/n) + τ²), n - 1 degrees of freedom.
- τ is a model-discrepancy term (our lake, protocol and implementation against the report's),
  stated by the caller; it is to be set by the recovery of planted settings, not called
  reading precision.
- :func:`number_score` applies them to a report number: a ratio as it is, an episode number on
  a log scale, a "never" as a mixture (p(never) = (#never + ½)/(n + 1), times the density
  among the seeds that have a number), a path length as a category (add-½ frequencies).
  :func:`setting_score` sums over numbers, which treats them as independent.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

__all__ = ["crps", "log_score", "number_score", "setting_score", "NEVER_SHIFT"]

#: The add-½ of the share of seeds that never have a number, and of each path length.
NEVER_SHIFT = 0.5


def _abs_normal(mu: np.ndarray, sigma: float) -> np.ndarray:
    """E|Z| for Z ~ N(mu, sigma²) (|mu| when sigma is 0)."""
    if sigma == 0:
        return np.abs(mu)
    z = mu / sigma
    return sigma * (2 * stats.norm.pdf(z) + z * (2 * stats.norm.cdf(z) - 1))


def crps(values, y: float, tau: float = 0.0) -> float:
    """The CRPS of the ensemble ``values`` (each seed convolved with N(0, ``tau``²)) at ``y``."""
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0 or not math.isfinite(y) or tau < 0:
        raise ValueError("crps: expected seeds, a finite number and tau >= 0")
    near = _abs_normal(x - y, tau).mean()
    spread = _abs_normal(x[:, None] - x[None, :], math.sqrt(2) * tau).mean()
    return float(near - 0.5 * spread)


def log_score(values, y: float, tau: float = 0.0) -> float:
    """Minus the log density at ``y`` of the Student-t predictive of ``values`` (location the
    mean, scale √(s²(1 + 1/n) + ``tau``²), n - 1 degrees of freedom; a normal of scale ``tau``
    with one seed). Infinite where the scale is 0 and ``y`` is not the seeds' value."""
    x = np.asarray(values, dtype=float).ravel()
    n = x.size
    if n == 0 or not math.isfinite(y) or tau < 0:
        raise ValueError("log_score: expected seeds, a finite number and tau >= 0")
    var = (x.var(ddof=1) * (1 + 1 / n) if n > 1 else 0.0) + tau ** 2
    if var == 0:
        return 0.0 if y == x[0] else math.inf
    scale = math.sqrt(var)
    if n > 1:
        return float(-stats.t.logpdf(y, df=n - 1, loc=x.mean(), scale=scale))
    return float(-stats.norm.logpdf(y, loc=x.mean(), scale=scale))


def number_score(kind: str, y: float | None, values, tau: float = 0.0,
                 score: str = "log") -> float:
    """The score of one report number ``y`` (None: never) against a setting's seeds
    ``values`` (NaN: a seed that never has one). ``kind``: ``"ratio"``, ``"episodes"`` (on a
    log scale; ``tau`` is then on that scale) or ``"length"`` (a category). ``score``:
    ``"log"`` or ``"crps"`` for the continuous part."""
    x = np.asarray(values, dtype=float).ravel()
    n = x.size
    finite = x[np.isfinite(x)]
    if kind == "length":
        key = math.inf if y is None else float(y)
        cats = np.where(np.isfinite(x), x, math.inf)
        m = len(set(cats.tolist()) | {key})
        return float(-math.log((np.sum(cats == key) + NEVER_SHIFT) / (n + NEVER_SHIFT * m)))
    p_never = (n - finite.size + NEVER_SHIFT) / (n + 1)
    if y is None:
        return float(-math.log(p_never))
    if finite.size == 0:  # every seed never: the number itself is the (1 - p_never) mass only
        return float(-math.log(1 - p_never)) + (math.inf if score == "log" else 1e6)
    if kind == "episodes":
        finite, y = np.log(finite), math.log(y)
    elif kind != "ratio":
        raise ValueError(f"kind: expected ratio, episodes or length, got {kind!r}")
    part = log_score(finite, y, tau) if score == "log" else crps(finite, y, tau)
    return float(-math.log(1 - p_never)) + part


def setting_score(numbers, tau: dict[str, float] | None = None, score: str = "log") -> float:
    """The sum of :func:`number_score` over ``numbers``, each ``(kind, y, values)``: the
    numbers are treated as independent."""
    tau = tau or {}
    return float(sum(number_score(kind, y, values, tau.get(kind, 0.0), score)
                     for kind, y, values in numbers))
