"""A study's runs in groups: per group of the results table (:func:`frozenlab.study.load_results`,
one row per run), each metric's mean over the group's runs with its 95% bootstrap interval
(:func:`frozenlab.metrics.bootstrap_ci`, the report's). ``frozenlab results`` prints it, and the
report's table of every setting (:mod:`frozenlab.report.every_setting`) is it, grouped by
setting."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from .._files import jsonable
from ..metrics import CONDITIONAL, bootstrap_ci

__all__ = ["BY_SETTING", "group_rows", "gated_values"]

#: One group per setting: the seeds of a lake, environment, algorithm and setting pooled.
BY_SETTING = ("lake", "environment", "algorithm", "setting")


def group_rows(df: pd.DataFrame, by: Sequence[str],
               metrics: Sequence[tuple[str, str]]) -> list[dict]:
    """One row per group of ``df`` by the columns ``by``, in the order the groups first appear
    (the study's grid order): the grouping columns (as JSON holds them), ``runs``, then for
    each ``(name, column)`` of ``metrics`` the mean of that column over the group's runs with a
    value (``<name>_mean``), the 95% bootstrap interval of that mean (``_low``, ``_high``) and
    how many runs have a value (``_n``); None where none has one. A run without a correct
    policy has no episodes to correct and no final path length (NaN in ``load_results``), so
    those average the runs that found one, as the report's tables do. ``ValueError`` for a
    column ``df`` lacks."""
    by = list(by)
    missing = [c for c in [*by, *(source for _, source in metrics)] if c not in df.columns]
    if missing:
        raise ValueError(f"results: no column {missing[0]!r} (a study written by an older "
                         "frozenlab?)")
    # the groups' rows, in the order the groups first appear, each in the table's order
    codes = df.groupby(by, sort=False, dropna=False).ngroup().to_numpy()
    members = np.argsort(codes, kind="stable")
    groups = np.split(members, np.flatnonzero(np.diff(codes[members])) + 1) if len(df) else []
    keys = [df[col].to_numpy() for col in by]
    columns = {source: gated_values(df, source) for _, source in metrics}
    rows = []
    for group in groups:
        row: dict = {col: jsonable(k[group[0]]) for col, k in zip(by, keys, strict=True)}
        row["runs"] = len(group)
        for name, source in metrics:
            values = columns[source][group]
            mean, low, high = bootstrap_ci(values)
            row.update({f"{name}_{part}": (None if math.isnan(x) else x)
                        for part, x in (("mean", mean), ("low", low), ("high", high))})
            row[f"{name}_n"] = int((~np.isnan(values)).sum())
        rows.append(row)
    return rows


def gated_values(df: pd.DataFrame, metric: str) -> np.ndarray:
    """The column ``metric`` as floats (NaN where not a number), and NaN where its gate
    (:data:`frozenlab.metrics.CONDITIONAL`) is not set (a missing flag is not set): the final
    path length of a run whose policy is not correct is not averaged. The report's table cells
    and :func:`group_rows` read the gated metrics through it."""
    values = pd.to_numeric(df[metric], errors="coerce").to_numpy(dtype=float)
    gate = CONDITIONAL.get(metric)
    if gate is not None and gate in df.columns:
        flag = df[gate]
        keep = flag.notna().to_numpy() & flag.fillna(False).astype(bool).to_numpy()
        values = np.where(keep, values, np.nan)
    return values
