"""The checks of a calibration (:mod:`frozenlab.calibrate`): does the data identify each choice,
does a choice fitted on two environments predict the third, and what would a setting drawn at
random, or the best one, give on the headline's statistic. Pure functions of the
:class:`~frozenlab.calibrate.Grid` arrays; nothing here trains.

Identification
==============

The sweep's seeds are resampled with replacement (:data:`RESAMPLES` times, seeded; one draw of
seed indices for every setting, as seeds are paired across settings) and the choice is made
again on each resample, among the compatible settings; a resample whose best score several
settings share gives each of them an equal part of its vote (grid order breaks the fit's ties,
but it is no evidence). ``chosen_share`` is the share of the votes the choice gets; the data
*identify* it when that share is more than :data:`IDENTIFIED` (a majority); ``near`` lists the
other settings with at least :data:`NEAR` of the votes. The margin is the runner-up's score
minus the choice's.

Leaving one environment out
===========================

For each environment E of a (lake, algorithm): the setting that scores best on the other
environments, and its score on E (``score``), beside the score on E of the choice fitted on all
(``chosen_score``) and the median over the compatible settings of their scores on E
(``median_score``): a fit that predicts E scores well below the median.

The headline's statistic on the grid
====================================

For each compatible setting, how many of the target's *informative* numbers (every ratio and
episode number, and the episode lengths that are not the lake's shortest path) lie within the
middle 95% of its single runs (:func:`frozenlab.metrics.within_runs`, the headline's statistic;
the report's falling against our falling + cut). ``baseline``: that count summed over the
(lake, algorithm) pairs for one compatible setting each, drawn at random (:data:`DRAWS` draws,
seeded): its median and range. ``ceiling``: the sum of each pair's best count, the most any one
setting per pair reaches. A pair without a compatible setting counts 0 of its numbers.
``unreachable``: the informative numbers that no compatible setting reaches.
"""

from __future__ import annotations

import numpy as np

from .calibrate import (
    COLUMNS,
    FIT_COLUMNS,
    Grid,
    number_scores,
    setting_scores,
)
from .metrics import within_runs

__all__ = ["RESAMPLES", "IDENTIFIED", "NEAR", "DRAWS", "identification", "leave_one_out",
           "within_counts", "headline"]

RESAMPLES = 1000
IDENTIFIED = 0.5
NEAR = 0.1
DRAWS = 1000


def identification(grid: Grid, chosen: int, resamples: int = RESAMPLES,
                   seed: int = 0) -> dict:
    """How firmly the data choose setting ``chosen`` of ``grid`` (module docstring):
    ``chosen_share``, ``identified``, ``near`` (settings and their shares, most chosen first)
    and ``resamples``."""
    n = len(grid.seeds)
    idx = np.random.default_rng(seed).integers(0, n, size=(resamples, n))
    scores = np.where(grid.compatible[:, None], setting_scores(grid, idx), np.inf)
    best = scores.min(axis=0)
    # a resample whose best score is shared splits its vote among the tied settings: grid
    # order breaks the fit's ties, but it is no evidence for either
    tied = np.isfinite(best) & (scores <= best + 1e-9)
    shares = (tied / np.maximum(1, tied.sum(axis=0))).sum(axis=1) / max(1, resamples)
    near = [{"setting": grid.settings[i], "share": float(shares[i])}
            for i in np.argsort(-shares, kind="stable")
            if i != chosen and shares[i] >= NEAR]
    share = float(shares[chosen])
    return {"chosen_share": share, "identified": share > IDENTIFIED, "near": near,
            "resamples": resamples}


def _env_score(grid: Grid, e: int) -> np.ndarray:
    return setting_scores(grid, environments=[e])


def leave_one_out(grid: Grid, chosen: int) -> list[dict]:
    """For each environment of ``grid`` (when it has two or more): the fit on the others and
    its score on the one left out (module docstring)."""
    out: list[dict] = []
    envs = range(len(grid.environments))
    if len(grid.environments) < 2 or not grid.compatible.any():
        return out
    for e in envs:
        others = [k for k in envs if k != e]
        fit = setting_scores(grid, environments=others)
        masked = np.where(grid.compatible, fit, np.inf)
        pick = int(np.argmin(masked))
        held = _env_score(grid, e)
        out.append({"held_out": grid.environments[e], "setting": grid.settings[pick],
                    "score": float(held[pick]), "chosen_score": float(held[chosen]),
                    "median_score": float(np.median(held[grid.compatible])),
                    "same_as_chosen": pick == chosen})
    return out


def informative_numbers(grid: Grid) -> list[tuple[int, str]]:
    """The (environment index, key) of the grid's informative target numbers."""
    return [(e, key) for e in range(len(grid.environments)) for key in COLUMNS
            if grid.informative(e, key)]


def within_counts(grid: Grid) -> tuple[np.ndarray, dict[tuple[int, str], np.ndarray]]:
    """Per setting, how many informative target numbers lie within the middle 95% of its single
    runs, and per number which settings reach it (booleans over settings)."""
    hits: dict[tuple[int, str], np.ndarray] = {}
    for e, key in informative_numbers(grid):
        target = grid.targets[e][key]
        hits[e, key] = np.array([within_runs(target, grid.values[key][s, e])
                                 for s in range(len(grid.settings))], dtype=bool)
    counts = np.zeros(len(grid.settings), dtype=int)
    for h in hits.values():
        counts += h
    return counts, hits


def headline(grids: list[Grid], draws: int = DRAWS, seed: int = 0) -> dict:
    """The headline's statistic on the grid (module docstring): ``informative``, ``baseline``
    (``median``, ``low``, ``high``, ``draws``), ``ceiling`` and ``unreachable``."""
    rng = np.random.default_rng(seed)
    informative = 0
    ceiling = 0
    totals = np.zeros(draws, dtype=int)
    unreachable: list[dict] = []
    for grid in grids:
        counts, hits = within_counts(grid)
        informative += len(hits)
        compat = np.flatnonzero(grid.compatible)
        if compat.size == 0:
            continue
        ceiling += int(counts[compat].max())
        totals += counts[compat[rng.integers(0, compat.size, size=draws)]]
        for (e, key), h in hits.items():
            if not h[compat].any():
                unreachable.append({"lake": grid.lake, "algorithm": grid.algorithm,
                                    "environment": grid.environments[e], "metric": key})
    return {"informative": informative,
            "baseline": {"median": float(np.median(totals)), "low": int(totals.min()),
                         "high": int(totals.max()), "draws": draws},
            "ceiling": ceiling, "unreachable": unreachable}


def score_terms(grid: Grid, s: int) -> dict[str, dict[str, float]]:
    """Setting ``s``'s score per environment and number (what its total is made of)."""
    return {env: {key: float(number_scores(grid, e, key)[s]) for key in FIT_COLUMNS}
            for e, env in enumerate(grid.environments)}
