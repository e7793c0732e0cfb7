"""Tables 1-6 of the report as text: our numbers (mean and 95% interval over seeds) beside
the report's single-run numbers, plus the columns the report lacked, and a grid study's table
of best settings.

The numbers come from :func:`build_tables` (one tidy table, :mod:`frozenlab.report.table_data`)
and :func:`best_settings` (:mod:`frozenlab.report.best`, the best-setting rule); this module
prints them:
:func:`tables_markdown` and :func:`tables_csv` (the report's tables.md and tables.csv),
:func:`table_blocks` (the cells the HTML and Markdown report lay out), the headline count of
the report's numbers inside our intervals (:func:`within_ci_headline`), one summary line per
table (:func:`table_summaries`) and the best settings (:func:`best_rows`,
:func:`best_settings_markdown`).
"""

from __future__ import annotations

import math
from typing import cast

import pandas as pd

from ..algorithms import LABELS
from .best import BEST_COLUMNS, BEST_RULE
from .columns import is_missing, ordered
from .reference import ENVIRONMENTS, ROW_LABELS, table_number
from .table_data import (
    CONDITIONAL,
    EXTRA_METRICS,
    MAIN_METRICS,
    METRIC_LABELS,
    RATIOS,
    within_ci_count,
    within_value,
)

__all__ = [
    "INSIDE_MARK",
    "OUTSIDE_MARK",
    "within_ci_headline",
    "within_ci_legend",
    "format_ours",
    "format_report",
    "table_blocks",
    "tables_preamble",
    "tables_markdown",
    "tables_csv",
    "table_summaries",
    "BEST_HEADER",
    "best_rows",
    "best_settings_markdown",
]

#: The marks beside our number: the report's number inside or outside our 95% interval.
INSIDE_MARK, OUTSIDE_MARK = "✓", "✗"


# ---------------------------------------------------------------------------- the headline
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
    if is_missing(never):  # tables made without the column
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
    labels = {None if is_missing(v) else str(v) for v in block["setting"]}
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
            within = within_value(row.get("report_within_ci"))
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


def best_settings_markdown(best: pd.DataFrame) -> str:
    """:func:`best_settings`' table as Markdown (a line saying how it chooses, then the
    table), e.g. for a README."""
    head, rows = best_rows(best)
    rows = [[c.replace("|", "\\|") for c in r] for r in rows]  # a grid label may hold one
    out = [BEST_RULE, "", _md_row(head), _md_row(["---"] * len(head))]
    out += [_md_row(r) for r in rows]
    return "\n".join(out) + "\n"
