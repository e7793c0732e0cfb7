"""Tables 1-6 of the report, rebuilt from many seeds: our mean and 95% bootstrap interval over
seeds beside the report's single-run number, plus the columns the report lacked.

:func:`build_tables` turns the results table (one row per run) into one tidy long table, one row
per (table, environment, metric), each of the report's numbers marked inside or outside our
interval (``report_within_ci``, the rule of :func:`frozenlab.metrics.within_interval`);
:func:`tables_markdown` and :func:`tables_csv` print it, :func:`within_ci_count` counts the
marks. For a grid study, :func:`best_settings` picks each (lake, environment, algorithm)'s best
setting and :func:`best_settings_markdown` prints the choice.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pandas as pd

from ..algorithms import LABELS
from ..metrics import aggregate, bootstrap_ci, within_interval
from .reference import (
    ALGORITHMS,
    ENVIRONMENTS,
    LAKES,
    ROW_LABELS,
    TABLE_COLUMNS,
    load_reference,
    reference_cell,
    table_number,
)

__all__ = [
    "MAIN_METRICS",
    "EXTRA_METRICS",
    "METRIC_LABELS",
    "ordered",
    "table_keys",
    "cell_values",
    "TABLE_COLUMNS_OUT",
    "INSIDE_MARK",
    "OUTSIDE_MARK",
    "build_tables",
    "format_ours",
    "format_report",
    "within_ci_count",
    "within_ci_headline",
    "within_ci_legend",
    "table_blocks",
    "tables_preamble",
    "tables_markdown",
    "tables_csv",
    "table_summaries",
    "is_grid",
    "BEST_COLUMNS",
    "BEST_HEADER",
    "BEST_RULE",
    "best_settings",
    "best_rows",
    "best_settings_markdown",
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


def ordered(values, known) -> list:
    """``values`` without repeats: the ``known`` ones in their order, then the rest sorted."""
    present = list(dict.fromkeys(str(v) for v in values))
    return [k for k in known if k in present] + sorted(v for v in present if v not in known)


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


def _flag(series: pd.Series) -> np.ndarray:
    return np.array([bool(v) if v is not None and not (isinstance(v, float) and math.isnan(v))
                     else False for v in series], dtype=bool)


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
        return _flag(rows[metric]).astype(float), n
    values = pd.to_numeric(rows[metric], errors="coerce").to_numpy(dtype=float)
    gate = CONDITIONAL.get(metric)
    if gate is not None and gate in rows.columns:
        values = np.where(_flag(rows[gate]), values, math.nan)
    return values, n


#: The columns of :func:`build_tables` (and of tables.csv), in order.
TABLE_COLUMNS_OUT = ("table", "algorithm", "lake", "environment", "metric", "label", "mean",
                     "low", "high", "n", "of", "report", "report_never", "report_within_ci",
                     "report_within_runs", "setting", "settings")


def _missing(v) -> bool:
    return v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v))


def _report_row(algorithm: str, lake: str, environment: str) -> bool:
    """Whether the report has a row for this (algorithm, lake, environment)."""
    tables = load_reference()["tables"]
    return tables.get(algorithm, {}).get(lake, {}).get(environment) is not None


def _settings(rows: pd.DataFrame) -> tuple[str | None, int]:
    """The setting label the runs share (None if they have several, or no ``setting``
    column) and how many distinct settings they pool (0 without a ``setting`` column)."""
    if "setting" not in rows.columns:
        return None, 0
    labels = list(dict.fromkeys(str(v) for v in rows["setting"] if not _missing(v)))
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
    rows = []
    cells = {key: group for key, group in
             results.groupby(["algorithm", "lake", "environment"], sort=False)}
    for number, algorithm, lake in table_keys(results):
        envs = ordered(results.loc[(results["algorithm"] == algorithm)
                                   & (results["lake"] == lake), "environment"], ENVIRONMENTS)
        for environment in envs:
            ref = reference_cell(algorithm, lake, environment)
            in_report = _report_row(algorithm, lake, environment)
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


#: The middle share of our single runs that :func:`_within_runs` asks the report's number to
#: lie in.
RUNS_SHARE = 0.95


def _within_runs(report: float, values: np.ndarray, never: bool) -> bool:
    """Whether the report's single run looks like one of ours: its number lies between the
    2.5th and 97.5th percentiles of our seeds' values (numpy's linear interpolation; the seeds
    that have a value); its "never" when at least one of our seeds has no value either."""
    finite = values[np.isfinite(values)]
    if never:
        return bool(finite.size < values.size)
    if finite.size == 0:
        return False
    tail = 100 * (1 - RUNS_SHARE) / 2
    low, high = np.percentile(finite, [tail, 100 - tail])
    return within_interval(report, float(low), float(high))


#: The marks beside our number: the report's number inside or outside our 95% interval.
INSIDE_MARK, OUTSIDE_MARK = "✓", "✗"


def _within(value, where: str = "report_within_ci") -> bool | None:
    """A ``report_within_ci`` entry as True, False or None (also as read back from a CSV)."""
    if _missing(value):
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
    marks = [_within(v, column) for v in tables[column]]
    return sum(m is True for m in marks), sum(m is not None for m in marks)


def within_ci_headline(tables: pd.DataFrame) -> str:
    """The sentence "N of M report numbers inside our 95% intervals.", or that there is
    nothing to compare when no table of ``tables`` is in the report."""
    inside, total = within_ci_count(tables)
    if total == 0:
        return "No report numbers to compare with: none of these tables is in the report."
    text = f"{inside} of {total} report numbers inside our 95% intervals."
    if "report_within_runs" in tables.columns:
        runs, of = within_ci_count(tables, "report_within_runs")
        text += (f" {runs} of {of} within the middle 95% of our single runs (what one run, as "
                 "the report has, could give).")
    return text


def within_ci_legend() -> str:
    """What the headline counts and what the marks beside our numbers mean."""
    return ("The report's numbers are its ratio of reaching, ratio of falling, episode number "
            f"and episode length of each row it has. {INSIDE_MARK} inside: the report's number "
            f"lies in our 95% interval; {OUTSIDE_MARK} outside: it does not. The report's None "
            "(never) is inside when 0 lies in the interval of the share of seeds that have a "
            "value. An interval of a mean over many seeds is narrow, and the report's numbers "
            "come from one run each: the second count asks only whether the report's number "
            "lies between the 2.5th and 97.5th percentiles of our seeds' values (its never: "
            "whether one of our seeds never found one either), as tables.csv's "
            "report_within_runs.")


# ---------------------------------------------------------------------------- formatting
def _num(x: float, metric: str) -> str:
    if metric in RATIOS:
        return f"{100 * x:.1f}%"
    if abs(x) >= 100 or x == round(x):
        return f"{x:.0f}"
    return f"{x:.1f}"


def _ours_parts(row) -> tuple[str, str]:
    """:func:`format_ours` in two parts: the number(s), and the ``(k/n seeds)`` note (or "")."""
    metric = row["metric"]
    if row["n"] == 0 or not math.isfinite(row["mean"]):
        text = "never" if metric in CONDITIONAL else "—"
    elif row["low"] == row["high"]:
        text = _num(row["mean"], metric)
    else:
        text = (f"{_num(row['mean'], metric)} [{_num(row['low'], metric)}, "
                f"{_num(row['high'], metric)}]")
    note = ""
    if metric in CONDITIONAL:
        note = f"({row['n']}/{row['of']} seeds)"
    elif metric == "found_correct":
        note = f"({round(row['mean'] * row['of'])}/{row['of']})"
    return text, note


def format_ours(row) -> str:
    """``mean [low, high]`` (one number if the seeds agree), with ``k/n seeds`` where the mean
    is over the seeds that found a policy; ``—`` if no seed has a value."""
    text, note = _ours_parts(row)
    return f"{text} {note}" if note else text


def _never(row) -> bool:
    never = row.get("report_never")
    if _missing(never):  # tables made without the column
        return table_number(row["algorithm"], row["lake"]) is not None
    return bool(never)


def format_report(row) -> str:
    """The report's number as it printed it: ``None`` where it says never, ``—`` where it has
    no number."""
    value = row["report"]
    metric = row["metric"]
    if not math.isfinite(value):
        return "None" if _never(row) else "—"
    if metric in RATIOS:
        return f"{round(100 * value, 6):g}%"
    return f"{value:g}"


def _mark(within: bool | None) -> str:
    return "" if within is None else (INSIDE_MARK if within else OUTSIDE_MARK)


def _md_row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _title(number: int, algorithm: str, lake: str, seeds: int) -> str:
    where = "" if table_number(algorithm, lake) else " (not in the report)"
    return (f"Table {number}{where}: {LABELS.get(algorithm, algorithm)} on the {lake} lake "
            f"({seeds} seed{'s' if seeds != 1 else ''})")


def _setting_note(block: pd.DataFrame) -> str:
    """The line under a table's title about its runs' setting: "Setting: LABEL" when they
    share one other than ``default``; a warning when a row pools several; else ""."""
    if "setting" not in block.columns:
        return ""
    labels = {None if _missing(v) else str(v) for v in block["setting"]}
    pooled = 0
    if "settings" in block.columns:
        pooled = int(pd.to_numeric(block["settings"], errors="coerce").fillna(0).max())
    if len(labels) == 1 and None not in labels:
        (label,) = labels
        return "" if label == "default" else f"Setting: {label}"
    if pooled > 1:
        return (f"Each row pools the runs of several settings (up to {pooled}); the best "
                "setting per lake, environment and algorithm is listed separately.")
    return ""


def table_blocks(tables: pd.DataFrame) -> list[dict]:
    """Each table as printable cells: ``{"number", "algorithm", "lake", "title", "note",
    "main": (header, rows), "extra": (header, rows), "cells", "extra_cells"}``.

    "main" is the report's layout (our number, marked ✓ or ✗ where the report has a number,
    beside the report's number), "extra" the columns it lacked; "note" is a line for under the
    title, naming the runs' setting when they share one that is not ``default`` ("" if none).
    "cells" and "extra_cells" hold the same per environment as ``(row label, [cell, ...])``,
    each cell a dict: ``metric``, ``label``, ``ours`` (:func:`format_ours`), its two parts
    ``value`` and ``seeds`` (the ``(k/n seeds)`` note or ""), ``report``
    (:func:`format_report`), ``within`` (True, False or None) and ``mark`` (✓, ✗ or "")."""
    blocks = []
    for key, block in tables.groupby(["table", "algorithm", "lake"], sort=True):
        number, algorithm, lake = cast("tuple[int, str, str]", key)
        envs = ordered(block["environment"], ENVIRONMENTS)
        # the first row of each (environment, metric), as a dict
        records: dict[tuple[str, str], dict] = {}
        for record in block.to_dict("records"):
            records.setdefault((record["environment"], record["metric"]), record)

        def cell(row: dict) -> dict:
            within = _within(row.get("report_within_ci"))
            value, seeds = _ours_parts(row)
            return {"metric": row["metric"],
                    "label": METRIC_LABELS.get(row["metric"], row["metric"]),
                    "ours": format_ours(row), "value": value, "seeds": seeds,
                    "report": format_report(row), "within": within, "mark": _mark(within)}

        cells = [(ROW_LABELS.get(env, env), [cell(records[(env, m)]) for m in MAIN_METRICS])
                 for env in envs]
        extra_cells = [(ROW_LABELS.get(env, env), [cell(records[(env, m)])
                                                    for m in EXTRA_METRICS]) for env in envs]
        main_head = [""]
        for metric in MAIN_METRICS:
            main_head += [f"{METRIC_LABELS[metric]} (ours)", "(report)"]
        main_rows = []
        for label, row_cells in cells:
            flat = [label]
            for c in row_cells:
                flat += [f"{c['ours']} {c['mark']}" if c["mark"] else c["ours"], c["report"]]
            main_rows.append(flat)
        extra_head = [""] + [METRIC_LABELS[m] for m in EXTRA_METRICS]
        extra_rows = [[label] + [c["ours"] for c in row_cells]
                      for label, row_cells in extra_cells]
        blocks.append({"number": int(number), "algorithm": algorithm, "lake": lake,
                       "title": _title(number, algorithm, lake, int(block["of"].max())),
                       "note": _setting_note(block),
                       "main": (main_head, main_rows), "extra": (extra_head, extra_rows),
                       "cells": cells, "extra_cells": extra_cells})
    return blocks


def tables_preamble(tables: pd.DataFrame) -> list[str]:
    """The lines above the tables: :func:`within_ci_headline` and, when the report has numbers
    here, :func:`within_ci_legend`."""
    lines = [within_ci_headline(tables)]
    if within_ci_count(tables)[1]:
        lines.append(within_ci_legend())
    return lines


def tables_markdown(tables: pd.DataFrame, level: int = 3, *,
                    blocks: list[dict] | None = None) -> str:
    """The headline and legend (:func:`tables_preamble`), then each table twice: the report's
    layout (ours, marked, beside the report's number), then the extra columns. ``blocks``:
    :func:`table_blocks` of ``tables``, if already made."""
    out = [line for text in tables_preamble(tables) for line in (text, "")]
    for block in table_blocks(tables) if blocks is None else blocks:
        out.append(f"{'#' * level} {block['title']}\n")
        if block.get("note"):
            out.append(f"{block['note']}\n")
        for part in ("main", "extra"):
            head, rows = block[part]
            out.append(_md_row(head))
            out.append(_md_row(["---"] * len(head)))
            out.extend(_md_row(r) for r in rows)
            out.append("")
    return "\n".join(out)


def tables_csv(tables: pd.DataFrame) -> str:
    """The tidy long table as CSV (full precision; empty cells where there is no number)."""
    return tables.to_csv(index=False, float_format="%.10g", na_rep="")


def table_summaries(tables: pd.DataFrame) -> list[str]:
    """One line per table: ratio of reaching and seeds with a correct policy per environment,
    with the report's ratio."""
    lines = []
    for (number, algorithm, lake), block in tables.groupby(["table", "algorithm", "lake"],
                                                            sort=True):
        parts = []
        for env in ordered(block["environment"], ENVIRONMENTS):
            reach = block[(block["environment"] == env)
                          & (block["metric"] == "ratio_reaching")].iloc[0]
            found = block[(block["environment"] == env)
                          & (block["metric"] == "found_correct")].iloc[0]
            ref = format_report(reach)
            k = round(found["mean"] * found["of"]) if math.isfinite(found["mean"]) else 0
            parts.append(f"{env} {_num(reach['mean'], 'ratio_reaching')} "
                         f"(report {ref}, correct {k}/{found['of']})")
        lines.append(f"Table {number} {algorithm} {lake}: reaching " + "; ".join(parts))
    return lines


# ---------------------------------------------------------------------------- best settings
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
_BEST_METRICS = ("found_correct", "ratio_reaching", "episodes_to_correct")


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


def best_settings(results: pd.DataFrame) -> pd.DataFrame:
    """For each (lake, environment, algorithm) of a grid study, its best setting: the one with
    the highest share of seeds with a correct policy, then the highest mean ratio of reaching,
    then the fewest mean episodes to a correct policy (over the seeds that found one; a setting
    where none did comes after those where some did), then the first in grid order (the order
    in which settings first appear in ``results``, which :func:`frozenlab.study.store.
    load_results` gives in the study's grid order).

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
    keys = ["lake", "environment", "algorithm", "setting"]
    found = _flag(results["found_correct"])
    frame = pd.DataFrame({
        **{k: results[k].astype(str).to_numpy() for k in keys},
        "found_correct": found.astype(float),
        "ratio_reaching": pd.to_numeric(results["ratio_reaching"], errors="coerce")
        .to_numpy(dtype=float),
        "episodes_to_correct": np.where(found, pd.to_numeric(
            results["episodes_to_correct"], errors="coerce").to_numpy(dtype=float), math.nan),
    })
    grid_order = {s: i for i, s in enumerate(dict.fromkeys(frame["setting"]))}
    points = frame.groupby(keys, sort=False)[list(_BEST_METRICS)].mean().reset_index()
    points["_found"] = -points["found_correct"]
    points["_reach"] = -points["ratio_reaching"].fillna(-math.inf)
    points["_episodes"] = points["episodes_to_correct"].fillna(math.inf)
    points["_order"] = points["setting"].map(grid_order)
    ranked = points.sort_values(["_found", "_reach", "_episodes", "_order"], kind="stable")
    best = ranked.drop_duplicates(keys[:3], keep="first").set_index(keys[:3])
    compared = points.groupby(keys[:3], sort=False).size()
    groups = {key: g for key, g in frame.groupby(keys, sort=False)}

    rows = []
    for lake in ordered(frame["lake"], LAKES):
        for env in ordered(frame.loc[frame["lake"] == lake, "environment"], ENVIRONMENTS):
            algs = frame.loc[(frame["lake"] == lake) & (frame["environment"] == env),
                             "algorithm"]
            for alg in ordered(algs, ALGORITHMS):
                setting = str(best.loc[(lake, env, alg), "setting"])
                cell = groups[(lake, env, alg, setting)]
                row: dict = {"lake": lake, "environment": env, "algorithm": alg,
                             "setting": setting, "settings": int(compared[(lake, env, alg)]),
                             "seeds": len(cell)}
                for metric in _BEST_METRICS:
                    mean, low, high = bootstrap_ci(cell[metric].to_numpy())
                    row.update({f"{metric}_mean": mean, f"{metric}_low": low,
                                f"{metric}_high": high})
                row["episodes_to_correct_n"] = int(np.isfinite(
                    cell["episodes_to_correct"].to_numpy()).sum())
                rows.append(row)
    return pd.DataFrame(rows, columns=list(BEST_COLUMNS))


#: The header of :func:`best_rows`.
BEST_HEADER = ("lake", "environment", "algorithm", "best setting", "settings compared",
               "seeds with a correct policy", "ratio of reaching", "episodes to a correct policy")


def best_rows(best: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    """:func:`best_settings`' table as printable cells: (header, rows), each number as
    ``mean [low, high]`` with ``(k/n)`` seeds where it counts seeds."""
    if not isinstance(best, pd.DataFrame):
        raise ValueError(f"best: expected a pandas DataFrame from best_settings, got "
                         f"{type(best).__name__}")
    missing = [c for c in BEST_COLUMNS if c not in best.columns]
    if missing:
        raise ValueError(f"best: missing the column(s) {', '.join(missing)} (make it with "
                         "best_settings)")
    rows = []
    for r in best.to_dict("records"):
        seeds = int(r["seeds"])

        def show(metric: str, n: int, r=r, seeds=seeds) -> str:
            return format_ours({"metric": metric, "mean": r[f"{metric}_mean"],
                                "low": r[f"{metric}_low"], "high": r[f"{metric}_high"],
                                "n": n, "of": seeds})

        rows.append([str(r["lake"]), ROW_LABELS.get(r["environment"], str(r["environment"])),
                     LABELS.get(r["algorithm"], str(r["algorithm"])), str(r["setting"]),
                     str(int(r["settings"])), show("found_correct", seeds),
                     show("ratio_reaching", seeds),
                     show("episodes_to_correct", int(r["episodes_to_correct_n"]))])
    return list(BEST_HEADER), rows


#: How :func:`best_settings` chooses, as the report prints it.
BEST_RULE = ("The best setting of each lake, environment and algorithm: the most seeds with a "
             "correct policy, then the highest mean ratio of reaching, then the fewest mean "
             "episodes to a correct policy, then the first in grid order. Means over its seeds "
             "with 95% bootstrap intervals.")


def best_settings_markdown(best: pd.DataFrame) -> str:
    """:func:`best_settings`' table as Markdown (a line saying how it chooses, then the
    table), e.g. for a README."""
    head, rows = best_rows(best)
    rows = [[c.replace("|", "\\|") for c in r] for r in rows]  # a grid label may hold one
    out = [BEST_RULE, "", _md_row(head), _md_row(["---"] * len(head))]
    out += [_md_row(r) for r in rows]
    return "\n".join(out) + "\n"
