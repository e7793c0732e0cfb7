"""Values the tests compare the package against, computed independently of it."""

from __future__ import annotations

import numpy as np


def numpy_interval(x) -> tuple[float, float]:
    """metrics.bootstrap_ci's documented interval, written out with numpy: NaN dropped, one
    value (or all equal) is its own interval, else percentiles 2.5 and 97.5 of the means of
    10,000 resamples drawn by numpy.random.default_rng(0); (NaN, NaN) with no value."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan")
    if np.all(x == x[0]):
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(0)
    means = x[rng.integers(0, x.size, size=(10_000, x.size))].mean(axis=1)
    lo, hi = np.quantile(means, [0.025, 0.975])
    return float(lo), float(hi)
