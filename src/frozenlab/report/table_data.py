"""Tables 1-6 of the report as numbers: one tidy table, one row per (table, environment,
metric), our mean and 95% bootstrap interval over seeds beside the report's single-run number.

:func:`build_tables` makes it from the results table (one row per run), marking each of the
report's numbers inside or outside our interval (``report_within_ci``, the rule of
:func:`frozenlab.metrics.within_interval`) and within or outside the spread of our single runs
(``report_within_runs``); :func:`within_ci_count` counts the marks. Printing it is
:mod:`frozenlab.report.tables`' job.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..metrics import RUNS_SHARE, aggregate, bootstrap_ci, within_interval, within_runs
from .columns import flags, is_missing, ordered
from .reference import (
    ALGORITHMS,
    ENVIRONMENTS,
    LAKES,
    TABLE_COLUMNS,
    load_reference,
    reference_cell,
    table_number,
)

__all__ = [
    "MAIN_METRICS",
    "EXTRA_METRICS",
    "METRIC_LABELS",
    "RATIOS",
    "CONDITIONAL",
    "table_keys",
    "cell_values",
    "TABLE_COLUMNS_OUT",
    "build_tables",
    "RUNS_SHARE",
    "within_value",
    "within_ci_count",
]

#: The report's four columns.
MAIN_METRICS = tuple(TABLE_COLUMNS)
#: The columns the report lacked.
EXTRA_METRICS = ("ratio_timeout", "first_success", "episodes_to_optimal", "success_probability",
                 "found_correct", "correct_late")
METRIC_LABELS = {
    **TABLE_COLUMNS,
    "ratio_timeout": "ratio of cut episodes",
    "first_success": "first success",
    "episodes_to_optimal": "episodes to optimal policy",
    "success_probability": "final success probability",
    "found_correct": "seeds with a correct policy",
    "correct_late": "greedy correct, last half",
}
#: Metrics shown as percentages.
RATIOS = {"ratio_reaching", "ratio_falling", "ratio_timeout", "success_probability",
          "found_correct", "correct_late"}
#: Metrics averaged only over the seeds that found a correct (or optimal) policy; the table
#: shows how many did ("k/n seeds").
CONDITIONAL = {"episodes_to_correct": "found_correct", "final_path_length": "found_correct",
               "episodes_to_optimal": "found_optimal", "first_success": None}


def table_keys(results: pd.DataFrame) -> list[tuple[int, str, str]]:
    """``(number, algorithm, lake)`` of every table the results fill: the report's numbers 1-6
    for its cells, then 7, 8, ... for other algorithms or lakes in the study."""
    keys, extra = [], 7
    lakes = ordered(results["lake"], LAKES)
    for algorithm in ordered(results["algorithm"], ALGORITHMS):
        for lake in lakes:
            if not ((results["algorithm"] == algorithm) & (results["lake"] == lake)).any():
                continue
            number = table_number(algorithm, lake)
            if number is None:
                number, extra = extra, extra + 1
            keys.append((number, algorithm, lake))
    return sorted(keys)


def cell_values(results: pd.DataFrame, algorithm: str, lake: str, environment: str,
                metric: str) -> tuple[np.ndarray, int]:
    """The per-seed values one table cell averages (NaN where a seed has none) and the number of
    seeds in the cell. Episode number, episode length and episodes to optimal are kept only for
    the seeds that found a correct (optimal) policy; ``found_correct`` is 0/1."""
    rows = results[(results["algorithm"] == algorithm) & (results["lake"] == lake)
                   & (results["environment"] == environment)]
    return _values(rows, metric)


def _values(rows: pd.DataFrame, metric: str) -> tuple[np.ndarray, int]:
    """:func:`cell_values` of the cell whose runs are ``rows``."""
    n = len(rows)
    if n == 0 or metric not in rows.columns:
        return np.full(n, math.nan), n
    if metric in ("found_correct", "found_optimal"):
        return flags(rows[metric]).astype(float), n
    values = pd.to_numeric(rows[metric], errors="coerce").to_numpy(dtype=float)
    gate = CONDITIONAL.get(metric)
    if gate is not None and gate in rows.columns:
        values = np.where(flags(rows[gate]), values, math.nan)
    return values, n


#: The columns of :func:`build_tables` (and of tables.csv), in order.
TABLE_COLUMNS_OUT = ("table", "algorithm", "lake", "environment", "metric", "label", "mean",
                     "low", "high", "n", "of", "report", "report_never", "report_within_ci",
                     "report_within_runs", "setting", "settings")


def _report_row(reference: dict, algorithm: str, lake: str, environment: str) -> bool:
    """Whether the report (``reference``: :func:`~frozenlab.report.reference.load_reference`)
    has a row for this (algorithm, lake, environment)."""
    tables = reference["tables"]
    return tables.get(algorithm, {}).get(lake, {}).get(environment) is not None


def _settings(rows: pd.DataFrame) -> tuple[str | None, int]:
    """The setting label the runs share (None if they have several, or no ``setting``
    column) and how many distinct settings they pool (0 without a ``setting`` column)."""
    if "setting" not in rows.columns:
        return None, 0
    labels = list(dict.fromkeys(str(v) for v in rows["setting"] if not is_missing(v)))
    return (labels[0] if len(labels) == 1 else None), len(labels)


def build_tables(results: pd.DataFrame) -> pd.DataFrame:
    """One row per (table, environment, metric), columns :data:`TABLE_COLUMNS_OUT`:

    - ``table, algorithm, lake, environment, metric, label``: which cell;
    - ``mean, low, high``: our mean over seeds and its 95% bootstrap interval; ``n`` counts the
      seeds with a value, ``of`` the seeds run (episode number and length: only the seeds that
      found a correct policy have one);
    - ``report``: the report's number (NaN if it has none or says never); ``report_never``:
      True where the report says never (its null episode number or length);
    - ``report_within_ci``: for the report's four numbers (ratio of reaching, ratio of falling,
      episode number, episode length), True when our interval holds it (``low <= report <=
      high``), or, where it says never, when 0 lies in the bootstrap interval of the share of
      seeds that have a value (:func:`frozenlab.metrics.within_interval`); None where the report
      has no number (the other metrics, tables not in the report);
    - ``setting``: the setting label the cell's runs share (None when they pool several, or the
      results have no ``setting`` column); ``settings``: how many settings they pool (0 without
      a ``setting`` column)."""
    if not isinstance(results, pd.DataFrame):
        raise ValueError(f"results: expected a pandas DataFrame, got {type(results).__name__}")
    missing = [c for c in ("algorithm", "lake", "environment") if c not in results.columns]
    if missing:
        raise ValueError(f"results: missing the column(s) {', '.join(missing)}")
    reference = load_reference()
    rows = []
    cells = {key: group for key, group in
             results.groupby(["algorithm", "lake", "environment"], sort=False)}
    for number, algorithm, lake in table_keys(results):
        envs = ordered(results.loc[(results["algorithm"] == algorithm)
                                   & (results["lake"] == lake), "environment"], ENVIRONMENTS)
        for environment in envs:
            ref = reference_cell(algorithm, lake, environment, reference=reference)
            in_report = _report_row(reference, algorithm, lake, environment)
            cell = cells.get((algorithm, lake, environment))
            if cell is None:  # keys that groupby spells otherwise (not strings, missing)
                cell = results[(results["algorithm"] == algorithm) & (results["lake"] == lake)
                               & (results["environment"] == environment)]
            setting, n_settings = _settings(cell)
            for metric in MAIN_METRICS + EXTRA_METRICS:
                values, _ = _values(cell, metric)
                agg = aggregate(values.tolist())
                report = ref.get(metric, math.nan)
                never = bool(in_report and metric in MAIN_METRICS and math.isnan(report))
                within: bool | None = None
                if never:
                    _, share_low, _ = bootstrap_ci(np.isfinite(values).astype(float))
                    within = within_interval(None, agg["low"], agg["high"],
                                             share_low=share_low, count=int(agg["n"]))
                elif math.isfinite(report):
                    within = within_interval(report, agg["low"], agg["high"])
                runs = None if within is None else _within_runs(report, values, never)
                rows.append({
                    "table": number, "algorithm": algorithm, "lake": lake,
                    "environment": environment, "metric": metric,
                    "label": METRIC_LABELS[metric], **agg,
                    "report": report, "report_never": never, "report_within_ci": within,
                    "report_within_runs": runs, "setting": setting, "settings": n_settings,
                })
    frame = pd.DataFrame(rows, columns=list(TABLE_COLUMNS_OUT))
    frame["report_within_ci"] = frame["report_within_ci"].astype(object)
    frame["report_within_runs"] = frame["report_within_runs"].astype(object)
    return frame


def _within_runs(report: float, values: np.ndarray, never: bool) -> bool:
    """:func:`frozenlab.metrics.within_runs` of the report's number (None where it says
    never)."""
    return within_runs(None if never else report, values)


def within_value(value, where: str = "report_within_ci") -> bool | None:
    """A ``report_within_ci`` (or ``report_within_runs``) entry as True, False or None, also as
    read back from a CSV (``"True"``, ``"False"``, empty); anything else is refused naming
    ``where``."""
    if is_missing(value):
        return None
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, str) and value in ("True", "False"):
        return value == "True"
    raise ValueError(f"{where}: expected True, False or empty, got {value!r}")


def within_ci_count(tables: pd.DataFrame, column: str = "report_within_ci") -> tuple[int, int]:
    """(inside, total): how many of the report's numbers in ``tables`` (from
    :func:`build_tables`, or tables.csv read back) lie inside our 95% intervals, of how many
    it has there (rows whose ``report_within_ci`` is not None; 72 for the built-in study: 18
    rows × 4 numbers). ``column="report_within_runs"`` counts those within the middle 95% of
    our single runs instead."""
    if not isinstance(tables, pd.DataFrame):
        raise ValueError(f"tables: expected a pandas DataFrame, got {type(tables).__name__}")
    if column not in tables.columns:
        raise ValueError(f"tables: missing the column {column} (make it with build_tables)")
    marks = [within_value(v, column) for v in tables[column]]
    return sum(m is True for m in marks), sum(m is not None for m in marks)


