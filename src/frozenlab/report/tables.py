"""Tables 1-6 of the report, rebuilt from many seeds: our mean and 95% bootstrap interval over
seeds beside the report's single-run number, plus the columns the report lacked.

:func:`build_tables` turns the results table (one row per run) into one tidy long table, one row
per (table, environment, metric); :func:`tables_markdown` and :func:`tables_csv` print it.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pandas as pd

from ..algorithms import LABELS
from ..metrics import aggregate
from .reference import (
    ALGORITHMS,
    ENVIRONMENTS,
    LAKES,
    ROW_LABELS,
    TABLE_COLUMNS,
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
    "build_tables",
    "table_blocks",
    "tables_markdown",
    "tables_csv",
    "table_summaries",
]

#: The report's four columns.
MAIN_METRICS = tuple(TABLE_COLUMNS)
#: The columns the report lacked.
EXTRA_METRICS = ("ratio_timeout", "first_success", "episodes_to_optimal", "success_probability",
                 "found_correct")
METRIC_LABELS = {
    **TABLE_COLUMNS,
    "ratio_timeout": "ratio of cut episodes",
    "first_success": "first success",
    "episodes_to_optimal": "episodes to optimal policy",
    "success_probability": "final success probability",
    "found_correct": "seeds with a correct policy",
}
#: Metrics shown as percentages.
RATIOS = {"ratio_reaching", "ratio_falling", "ratio_timeout", "success_probability",
          "found_correct"}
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


def build_tables(results: pd.DataFrame) -> pd.DataFrame:
    """One row per (table, environment, metric): ``table, algorithm, lake, environment,
    metric, label, mean, low, high, n, of, report`` (the report's number, NaN if it has none or
    says never). ``n`` counts the seeds with a value, ``of`` the seeds run."""
    rows = []
    cells = {key: group for key, group in
             results.groupby(["algorithm", "lake", "environment"], sort=False)}
    for number, algorithm, lake in table_keys(results):
        envs = ordered(results.loc[(results["algorithm"] == algorithm)
                                   & (results["lake"] == lake), "environment"], ENVIRONMENTS)
        for environment in envs:
            ref = reference_cell(algorithm, lake, environment)
            cell = cells.get((algorithm, lake, environment))
            if cell is None:  # keys that groupby spells otherwise (not strings, missing)
                cell = results[(results["algorithm"] == algorithm) & (results["lake"] == lake)
                               & (results["environment"] == environment)]
            for metric in MAIN_METRICS + EXTRA_METRICS:
                values, _ = _values(cell, metric)
                agg = aggregate(values.tolist())
                rows.append({
                    "table": number, "algorithm": algorithm, "lake": lake,
                    "environment": environment, "metric": metric,
                    "label": METRIC_LABELS[metric], **agg,
                    "report": ref.get(metric, math.nan),
                })
    columns = ["table", "algorithm", "lake", "environment", "metric", "label", "mean", "low",
               "high", "n", "of", "report"]
    return pd.DataFrame(rows, columns=columns)


# ---------------------------------------------------------------------------- formatting
def _num(x: float, metric: str) -> str:
    if metric in RATIOS:
        return f"{100 * x:.1f}%"
    if abs(x) >= 100 or x == round(x):
        return f"{x:.0f}"
    return f"{x:.1f}"


def format_ours(row) -> str:
    """``mean [low, high]`` (one number if the seeds agree), with ``k/n seeds`` where the mean
    is over the seeds that found a policy; ``—`` if no seed has a value."""
    metric = row["metric"]
    if row["n"] == 0 or not math.isfinite(row["mean"]):
        text = "never" if metric in CONDITIONAL else "—"
    elif row["low"] == row["high"]:
        text = _num(row["mean"], metric)
    else:
        text = (f"{_num(row['mean'], metric)} [{_num(row['low'], metric)}, "
                f"{_num(row['high'], metric)}]")
    if metric in CONDITIONAL:
        text += f" ({row['n']}/{row['of']} seeds)"
    elif metric == "found_correct":
        text += f" ({round(row['mean'] * row['of'])}/{row['of']})"
    return text


def format_report(row) -> str:
    """The report's number as it printed it (``None`` where it found no policy)."""
    value = row["report"]
    metric = row["metric"]
    if not math.isfinite(value):
        return "None" if table_number(row["algorithm"], row["lake"]) else "—"
    if metric in RATIOS:
        return f"{round(100 * value, 6):g}%"
    return f"{value:g}"


def _md_row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _title(number: int, algorithm: str, lake: str, seeds: int) -> str:
    where = "" if table_number(algorithm, lake) else " (not in the report)"
    return (f"Table {number}{where}: {LABELS.get(algorithm, algorithm)} on the {lake} lake "
            f"({seeds} seed{'s' if seeds != 1 else ''})")


def table_blocks(tables: pd.DataFrame) -> list[dict]:
    """Each table as printable cells: ``{"number", "algorithm", "lake", "title", "main":
    (header, rows), "extra": (header, rows)}``; "main" is the report's layout (ours beside the
    report's number), "extra" the columns it lacked."""
    blocks = []
    for key, block in tables.groupby(["table", "algorithm", "lake"], sort=True):
        number, algorithm, lake = cast("tuple[int, str, str]", key)
        envs = ordered(block["environment"], ENVIRONMENTS)
        # the first row of each (environment, metric), as a dict
        cells: dict[tuple[str, str], dict] = {}
        for record in block.to_dict("records"):
            cells.setdefault((record["environment"], record["metric"]), record)

        main_head = [""]
        for metric in MAIN_METRICS:
            main_head += [f"{METRIC_LABELS[metric]} (ours)", "(report)"]
        main_rows = []
        for env in envs:
            row_cells = [ROW_LABELS.get(env, env)]
            for metric in MAIN_METRICS:
                row = cells[(env, metric)]
                row_cells += [format_ours(row), format_report(row)]
            main_rows.append(row_cells)
        extra_head = [""] + [METRIC_LABELS[m] for m in EXTRA_METRICS]
        extra_rows = [[ROW_LABELS.get(env, env)] + [format_ours(cells[(env, m)])
                                                     for m in EXTRA_METRICS] for env in envs]
        blocks.append({"number": int(number), "algorithm": algorithm, "lake": lake,
                       "title": _title(number, algorithm, lake, int(block["of"].max())),
                       "main": (main_head, main_rows), "extra": (extra_head, extra_rows)})
    return blocks


def tables_markdown(tables: pd.DataFrame, level: int = 3, *,
                    blocks: list[dict] | None = None) -> str:
    """Each table twice: the report's layout (ours beside the report's number), then the extra
    columns. ``blocks``: :func:`table_blocks` of ``tables``, if already made."""
    out = []
    for block in table_blocks(tables) if blocks is None else blocks:
        out.append(f"{'#' * level} {block['title']}\n")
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
