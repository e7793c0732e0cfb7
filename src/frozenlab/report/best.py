"""The best-setting rule of a grid study, defined once, and the two groupings it is applied to.

**The rule.** Among the settings of one group of runs, the best is the one with

1. the highest share of seeds that found a correct policy (``found_correct``; a missing flag
   counts as not found),
2. then the highest mean ratio of reaching (a setting with no value comes last),
3. then the fewest mean episodes to a correct policy, over the seeds that found one (a setting
   where none did comes after those where some did),
4. then the first in grid order: the setting whose first run comes first in ``results``
   (:func:`frozenlab.study.store.load_results` gives the runs in the study's grid order).

The means are taken over the group's runs (pooled over its environments where the group has
several). :data:`BEST_RULE` says it as the report prints it.

**The groupings.**

- :func:`best_settings`: per (lake, environment, algorithm), for the report's table of best
  settings, with each best setting's means and 95% bootstrap intervals;
- :func:`best_settings_by_cell`: per (lake, algorithm), the environments pooled (one setting
  for all of them, as the report tuned each algorithm once): the setting the report shows for a
  (lake, algorithm) the report's tables lack, and the "best setting" the claims are checked at.

:func:`is_grid` says whether a study has settings to choose from.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pandas as pd

from ..metrics import bootstrap_ci
from .columns import flags, ordered
from .reference import ALGORITHMS, ENVIRONMENTS, LAKES

__all__ = ["BEST_COLUMNS", "BEST_RULE", "BEST_RULE_SHORT", "is_grid", "best_settings",
           "best_settings_by_cell"]

#: The columns of :func:`best_settings`: the (lake, environment, algorithm), its best
#: ``setting``, how many ``settings`` were compared, the best setting's ``seeds``, and for
#: ``found_correct`` (share of seeds with a correct policy), ``ratio_reaching`` and
#: ``episodes_to_correct`` (over the seeds that found one, ``episodes_to_correct_n`` of them) the
#: mean and 95% bootstrap interval over seeds.
BEST_COLUMNS = ("lake", "environment", "algorithm", "setting", "settings", "seeds",
                "found_correct_mean", "found_correct_low", "found_correct_high",
                "ratio_reaching_mean", "ratio_reaching_low", "ratio_reaching_high",
                "episodes_to_correct_mean", "episodes_to_correct_low",
                "episodes_to_correct_high", "episodes_to_correct_n")
_BEST_NEEDS = ("lake", "environment", "algorithm", "setting", "ratio_reaching", "found_correct",
               "episodes_to_correct")
#: What the rule ranks on, in its order (the means over a setting's runs).
_MEASURES = ("found_correct", "ratio_reaching", "episodes_to_correct")

#: How the best setting is chosen (the rule of this module), as the report prints it.
BEST_RULE = ("The best setting of each lake, environment and algorithm: the most seeds with a "
             "correct policy, then the highest mean ratio of reaching, then the fewest mean "
             "episodes to a correct policy, then the first in grid order. Means over its seeds "
             "with 95% bootstrap intervals.")

#: The rule in one clause, for a sentence that names it.
BEST_RULE_SHORT = ("the most seeds with a correct policy over its environments, then the "
                   "highest mean ratio of reaching, then the fewest mean episodes to a correct "
                   "policy, then the first in grid order")


def is_grid(results: pd.DataFrame) -> bool:
    """Whether ``results`` come from a grid study: a ``setting`` column with more than one
    setting for some (lake, algorithm), so the tables pool settings and :func:`best_settings`
    has something to choose."""
    if not isinstance(results, pd.DataFrame):
        raise ValueError(f"results: expected a pandas DataFrame, got {type(results).__name__}")
    if "setting" not in results.columns or len(results) == 0:
        return False
    missing = [c for c in ("lake", "algorithm") if c not in results.columns]
    if missing:
        raise ValueError(f"results: missing the column(s) {', '.join(missing)}")
    labels = results[["lake", "algorithm", "setting"]].astype(str)
    return bool((labels.groupby(["lake", "algorithm"])["setting"].nunique() > 1).any())


def _measures(results: pd.DataFrame, by: tuple[str, ...]) -> pd.DataFrame:
    """What the rule reads of each run: the ``by`` names and ``setting`` as text (no
    ``setting`` column, or a missing id: ``default``), ``found_correct`` as 0/1,
    ``ratio_reaching``, and ``episodes_to_correct`` where the run found a correct policy (NaN
    elsewhere, or where the column is absent)."""
    n = len(results)
    found = (flags(results["found_correct"]) if "found_correct" in results.columns
             else np.zeros(n, dtype=bool))
    setting = (results["setting"].fillna("default").astype(str).to_numpy()
               if "setting" in results.columns else np.full(n, "default", dtype=object))

    def numbers(column: str) -> np.ndarray:
        if column not in results.columns:
            return np.full(n, math.nan)
        return pd.to_numeric(results[column], errors="coerce").to_numpy(dtype=float)

    return pd.DataFrame({
        **{k: results[k].astype(str).to_numpy() for k in by},
        "setting": setting,
        "found_correct": found.astype(float),
        "ratio_reaching": numbers("ratio_reaching"),
        "episodes_to_correct": np.where(found, numbers("episodes_to_correct"), math.nan),
    })


def _best_of(frame: pd.DataFrame, by: tuple[str, ...]) -> tuple[pd.Series, pd.Series]:
    """The rule applied to each ``by`` group of ``frame`` (from :func:`_measures`): the best
    setting per group, and how many settings each group compared (both indexed by ``by``)."""
    keys = [*by, "setting"]
    frame = frame.assign(_order=np.arange(len(frame)))
    grouped = frame.groupby(keys, sort=False)
    points = grouped[list(_MEASURES)].mean()
    points["_first"] = grouped["_order"].min()
    points = points.reset_index()
    ranked = points.assign(
        _found=-points["found_correct"],
        _reach=-points["ratio_reaching"].fillna(-math.inf),
        _episodes=points["episodes_to_correct"].fillna(math.inf),
    ).sort_values(["_found", "_reach", "_episodes", "_first"], kind="stable")
    best = ranked.drop_duplicates(list(by), keep="first").set_index(list(by))["setting"]
    return best, points.groupby(list(by), sort=False).size()


def best_settings_by_cell(results: pd.DataFrame) -> dict[tuple[str, str], str]:
    """Each (lake, algorithm)'s best setting in ``results`` (one row per run) by this module's
    rule, its environments pooled: ``{(lake, algorithm): setting id}``, in the order the cells
    first appear. Runs without a ``setting`` column share the setting ``default``; a missing
    ``found_correct``, ``ratio_reaching`` or ``episodes_to_correct`` column counts as no seed
    found / no value."""
    if not isinstance(results, pd.DataFrame):
        raise ValueError(f"results: expected a pandas DataFrame, got {type(results).__name__}")
    missing = [c for c in ("lake", "algorithm") if c not in results.columns]
    if missing:
        raise ValueError(f"results: missing the column(s) {', '.join(missing)}")
    best, _ = _best_of(_measures(results, ("lake", "algorithm")), ("lake", "algorithm"))
    cells = cast("list[tuple[str, str]]", best.index.tolist())  # a 2-level index: pairs
    return {(str(lake), str(alg)): str(s) for (lake, alg), s in zip(cells, best, strict=True)}


def best_settings(results: pd.DataFrame) -> pd.DataFrame:
    """For each (lake, environment, algorithm) of a grid study, its best setting by this
    module's rule (see the module docstring), with that setting's means and intervals.

    ``results``: one row per run with the columns ``lake, environment, algorithm, setting,
    ratio_reaching, found_correct, episodes_to_correct``. Returns one row per (lake,
    environment, algorithm), the report's lakes, environments and algorithms first, columns
    :data:`BEST_COLUMNS`; the intervals are bootstrapped for the best settings alone, so a
    grid of thousands of settings ranks quickly."""
    if not isinstance(results, pd.DataFrame):
        raise ValueError(f"results: expected a pandas DataFrame, got {type(results).__name__}")
    missing = [c for c in _BEST_NEEDS if c not in results.columns]
    if missing:
        raise ValueError(f"results: missing the column(s) {', '.join(missing)} (best_settings "
                         "compares the settings of a study's runs)")
    if len(results) == 0:
        raise ValueError("results: no runs to compare")
    by = ("lake", "environment", "algorithm")
    frame = _measures(results, by)
    best, compared = _best_of(frame, by)
    groups = {key: g for key, g in frame.groupby([*by, "setting"], sort=False)}

    rows = []
    for lake in ordered(frame["lake"], LAKES):
        for env in ordered(frame.loc[frame["lake"] == lake, "environment"], ENVIRONMENTS):
            algs = frame.loc[(frame["lake"] == lake) & (frame["environment"] == env),
                             "algorithm"]
            for alg in ordered(algs, ALGORITHMS):
                setting = str(best[(lake, env, alg)])
                cell = groups[(lake, env, alg, setting)]
                row: dict = {"lake": lake, "environment": env, "algorithm": alg,
                             "setting": setting, "settings": int(compared[(lake, env, alg)]),
                             "seeds": len(cell)}
                for metric in _MEASURES:
                    mean, low, high = bootstrap_ci(cell[metric].to_numpy())
                    row.update({f"{metric}_mean": mean, f"{metric}_low": low,
                                f"{metric}_high": high})
                row["episodes_to_correct_n"] = int(np.isfinite(
                    cell["episodes_to_correct"].to_numpy()).sum())
                rows.append(row)
    return pd.DataFrame(rows, columns=list(BEST_COLUMNS))
