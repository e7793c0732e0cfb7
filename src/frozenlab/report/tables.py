"""Tables 1-6 of the report as text: our numbers (mean and 95% interval over seeds) beside
the report's single-run numbers, plus the columns the report lacked, and a grid study's table
of best settings.

The numbers come from :func:`build_tables` (one tidy table, :mod:`frozenlab.report.table_data`)
and :func:`best_settings` (:mod:`frozenlab.report.best`, the best-setting rule); this module
prints them:
:func:`tables_markdown` and :func:`tables_csv` (the report's tables.md and tables.csv),
:func:`table_blocks` (the cells the HTML and Markdown report lay out), the headline count of
the report's numbers (:func:`headline`: the informative ones within our single runs, then
inside our intervals, the trivial ones apart) with the calibration's baseline and ceiling
beside it (:func:`headline_context`), one summary line per table (:func:`table_summaries`) and
the best settings (:func:`best_rows`, :func:`best_settings_markdown`). The reading of the
tables in sentences is :mod:`frozenlab.report.reading`'s.
"""

from __future__ import annotations

import math
from typing import cast

import pandas as pd

from ..algorithms import LABELS
from .best import BEST_COLUMNS, BEST_RULE
from .calibration_file import check_calibration, kept_calibration
from .columns import is_missing, ordered
from .reading import reading
from .reference import ENVIRONMENTS, ROW_LABELS, table_number
from .reproduce import train_lines_markdown
from .table_data import (
    CONDITIONAL,
    EXTRA_METRICS,
    MAIN_METRICS,
    METRIC_LABELS,
    OLD_READING,
    RATIOS,
    READINGS,
    headline_counts,
    within_value,
)
from .table_notes import (
    INSIDE_MARK,
    NOT_COMPARABLE_MARK,
    OUTSIDE_MARK,
    comparable_note,
    cut_note,
    falling_row,
    setting_note,
)

__all__ = [
    "INSIDE_MARK",
    "OUTSIDE_MARK",
    "NOT_COMPARABLE_MARK",
    "headline",
    "headline_context",
    "within_ci_legend",
    "format_ours",
    "format_report",
    "table_blocks",
    "tables_preamble",
    "target_of",
    "tables_markdown",
    "tables_csv",
    "table_summaries",
    "BEST_HEADER",
    "best_rows",
    "best_settings_markdown",
]


# ---------------------------------------------------------------------------- the headline
def _calibration(tables: pd.DataFrame, calibration: dict | None) -> dict | None:
    """``calibration`` if given, else the one :func:`build_tables` kept with ``tables``."""
    if calibration is not None:
        return check_calibration(calibration)
    return kept_calibration(tables)


def headline(tables: pd.DataFrame) -> str:
    """The headline over the report's numbers in ``tables`` (:func:`headline_counts`): the
    informative ones within the middle 95% of our single runs first (the report's numbers are
    single runs), then inside our 95% intervals, then how many are not comparable (counted as
    not matched), and apart, the trivial ones. Or that there is nothing to compare when no
    table of ``tables`` is in the report."""
    c = headline_counts(tables)
    if c["numbers"] == 0:
        return "No report numbers to compare with: none of these tables is in the report."
    n = c["informative"]
    text = (f"{c['runs']} of {n} informative report numbers within the middle 95% of our "
            f"single runs (what one run, as the report has, could give); {c['ci']} of {n} "
            "inside our 95% intervals.")
    if c["not_comparable"]:
        text += (f" {c['not_comparable']} of the {n} are not comparable with the report and "
                 "count as not matched.")
    if c["trivial"]:
        text += (f" Apart, the {c['trivial']} trivial numbers (an episode length equal to "
                 f"the shortest path, which any converged policy gives): {c['trivial_runs']} "
                 f"of {c['trivial']} within our single runs.")
    return text


def _metric_name(metric: str) -> str:
    return {"ratio_reaching": "ratio of reaching", "ratio_falling": "ratio of falling",
            "episodes_to_plateau": "episode number", "episodes_to_stable": "episode number",
            "episode_number": "episode number",
            "final_path_length": "episode length"}.get(metric, metric)


def headline_context(calibration: dict | None) -> str:
    """The baseline and the ceiling beside the headline, from the calibration's ``headline``
    (:mod:`frozenlab.report.calibration_file`): the same count for one grid setting per (lake,
    algorithm) drawn at random (median and range) and the most any one setting per (lake,
    algorithm) reaches, the numbers no setting reaches, and what they mean; "" without a
    calibration or a headline in it."""
    head = None if calibration is None else check_calibration(calibration).get("headline")
    if head is None:
        return ""
    study = calibration.get("study", {}) if calibration else {}
    seeds = study.get("seeds") if isinstance(study, dict) else None
    where = "the calibration sweep"
    if isinstance(seeds, list) and seeds:
        where += f" (seeds {min(seeds)}–{max(seeds)})"
    n, base = head["informative"], head["baseline"]
    text = (f"On {where}, in-sample and by the count before the headline above (reaching "
            "and falling apart, the episode number as episodes to stable reaching), so not "
            "on its footing: one grid setting per lake and algorithm drawn at "
            f"random matches {base['median']:g} of {n} (median; {base['low']:g} to "
            f"{base['high']:g} over {base['draws']} draws), and the best one setting per lake "
            f"and algorithm matches {head['ceiling']} of {n} on the seeds that chose it. The "
            "first is what a setting chosen without the report gives, the second the most "
            "this grid allows: what fitting adds lies between them.")
    missing = head.get("unreachable", [])
    if missing:
        items = [f"{LABELS.get(u['algorithm'], u['algorithm'])} on {u['lake']}, "
                 f"{ROW_LABELS.get(u['environment'], u['environment'])}: "
                 f"{_metric_name(u['metric'])}" for u in missing]
        text += (f" No setting of the grid matches {len(items)} of them: "
                 + "; ".join(items) + ".")
    return text


def within_ci_legend() -> str:
    """What the headline counts and what the marks beside our numbers mean."""
    return ("The report's numbers are its ratio of reaching, ratio of falling, episode number "
            f"and episode length of each row it has. {INSIDE_MARK}: the report's number lies "
            "within the middle 95% of our single runs (between the 2.5th and 97.5th "
            "percentiles of our seeds' values; its None, never: one of our seeds never has one "
            f"either), tables.csv's report_within_runs; {OUTSIDE_MARK}: it does not; "
            f"{NOT_COMPARABLE_MARK}: the cell cannot be compared with the report "
            "(report_comparable False) and counts as not matched. The second count asks "
            "whether the report's number lies in our 95% bootstrap interval of the mean "
            "(report_within_ci): narrow over many seeds, while the report's numbers are single "
            "runs. An episode length equal to the shortest path is trivial (report_trivial): "
            "any converged policy gives it, so it is counted apart. The report's episode "
            "number, read off its training plots (\"the number of falls stabilizes at about "
            "1500\"), is compared with the episodes to the plateau: the first episode e ≥ W at "
            "which the share of reaching over the last W episodes reaches q′ × the run's "
            "plateau (its share of reaching over its last max(10% of training, 500) "
            "episodes; never below a plateau of 5%); beside it, the change point of the "
            "cumulative falls (its cross-check), the first correct greedy policy, correct to "
            "the end (the greedy policy correct after every later episode) and the old "
            "reading, episodes to stable reaching (from e on every window keeps a share q), "
            "on the same runs. Where episodes are cut, the report's ratio of falling (its "
            "reaching + falling = 1) is compared with our falling + cut.")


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
    if within_value(row.get("has_data"), "has_data") is False:
        return "no data", ""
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
    """``mean [low, high]`` (one number if the seeds agree), with ``k/n seeds`` where some
    seeds may have none; ``—`` if no seed has a value; ``no data`` where the results lack
    the metric."""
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


def _mark(row: dict) -> tuple[bool | None, str]:
    """Whether the report's number lies within the middle 95% of our single runs (None: no
    report number, no data, or not comparable) and the mark shown beside our number: ✓, ✗,
    n/c (not comparable) or ""."""
    comparable = within_value(row.get("report_comparable"), "report_comparable")
    within = within_value(row.get("report_within_runs"), "report_within_runs")
    if comparable is False:
        has_data = within_value(row.get("has_data"), "has_data") is not False
        return None, (NOT_COMPARABLE_MARK if has_data else "")
    return within, ("" if within is None else (INSIDE_MARK if within else OUTSIDE_MARK))


def _md_row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def target_of(tables: pd.DataFrame) -> dict | None:
    """What ``tables`` compare with (``attrs["target"]`` of :func:`build_tables`: ``shipped``,
    ``source``), None for none; tables made before targets were the report's."""
    return tables.attrs.get("target", {"shipped": True, "source": None})


def _in_target(block: pd.DataFrame) -> bool:
    """Whether the target has a number on some row of the table ``block``."""
    report = pd.to_numeric(block["report"], errors="coerce")
    never = [bool(v) for v in block["report_never"] if not is_missing(v)]
    return bool(report.notna().any() or any(never))


def _title(number: int, algorithm: str, lake: str, seeds: int, where: str = "") -> str:
    """The table's title; ``where``: " (not in the report)" and the like, or ""."""
    return (f"Table {number}{where}: {LABELS.get(algorithm, algorithm)} on the {lake} lake "
            f"({seeds} seed{'s' if seeds != 1 else ''})")


#: The printed tables of each of Tables 1-6, in order: the report's layout, the three
#: readings of the episode number side by side, the columns the report lacked.
PARTS = ("main", "readings", "extra")
#: Metrics of tables.csv the printed tables leave out, so that each fits a 1400-pixel window:
#: the episodes to an optimal policy (on a deterministic lake, correct to the end with a
#: shortest path; the readings table shows correct to the end).
CSV_ONLY = ("episodes_to_optimal",)


def table_blocks(tables: pd.DataFrame, calibration: dict | None = None) -> list[dict]:
    """Each table as printable cells: ``{"number", "algorithm", "lake", "title", "note",
    "main": (header, rows), "extra": (header, rows), "cells", "extra_cells"}``.

    "main" is the report's layout: ratio of reaching, ratio of falling (of falling + cut where
    episodes are cut), the episode number as episodes to stable reaching, then the episode
    length; our number, marked ✓, ✗ or n/c (:func:`within_ci_legend`) where the report has a
    number, beside the report's number. "readings" holds the three readings of the episode
    number side by side (episodes to stable reaching, first correct greedy policy, correct to
    the end), "extra" the columns the report lacked (but :data:`CSV_ONLY`). "note" is the
    lines for under the title: the runs' setting when they share one that is not
    ``default``, the falling + cut
    comparison, the cells not comparable ("" if none). "cells", "readings_cells" and
    "extra_cells" hold the same per environment as ``(row label, [cell, ...])``, each cell a
    dict: ``metric``, ``label``, ``ours`` (:func:`format_ours`), its two parts ``value`` and
    ``seeds`` (the ``(k/n
    seeds)`` note or ""), ``report`` (:func:`format_report`; for the two readings shown beside
    the stable one, the report's episode number again), ``compared`` (whether the report's
    number is compared with this one), ``within`` (True, False or None) and ``mark`` (✓, ✗,
    n/c or ""). ``calibration``: as for :func:`build_tables` (default: the one kept with
    ``tables``), for the reason a table is not comparable."""
    calibration = _calibration(tables, calibration)
    target = target_of(tables)
    blocks = []
    for key, block in tables.groupby(["table", "algorithm", "lake"], sort=True):
        number, algorithm, lake = cast("tuple[int, str, str]", key)
        envs = ordered(block["environment"], ENVIRONMENTS)
        # the first row of each (environment, metric), as a dict
        records: dict[tuple[str, str], dict] = {}
        for record in block.to_dict("records"):
            records.setdefault((record["environment"], record["metric"]), record)
        falling = falling_row(block)
        other = "ratio_falling" if falling == "ratio_falling_cut" else None
        # the reading compared with the report's episode number: the plateau's onset, or the
        # old reading where these runs lack it; the others are shown beside it in the readings
        # table (in the main table they would make it wider than a window)
        onset = block[block["metric"] == READINGS[0]]
        episode = (READINGS[0] if len(onset) and onset["has_data"].astype(bool).all()
                   else OLD_READING)
        others = [m for m in READINGS if m != episode]
        main_metrics = [m for m in MAIN_METRICS if m not in ("ratio_falling",
                                                             "ratio_falling_cut", *others)]
        main_metrics.insert(1, falling)
        extra_metrics = ([other] if other else []) + [m for m in EXTRA_METRICS
                                                       if m not in CSV_ONLY]

        def cell(row: dict, env: str, records=records, others=others,
                 episode=episode) -> dict:
            within, mark = _mark(row)
            value, seeds = _ours_parts(row)
            report = format_report(row)
            if row["metric"] in others:  # beside the compared reading: its report number
                report = format_report(records[(env, episode)])
            return {"metric": row["metric"],
                    "label": row.get("label") or METRIC_LABELS.get(row["metric"],
                                                                   row["metric"]),
                    "ours": format_ours(row), "value": value, "seeds": seeds,
                    "report": report, "compared": within_value(row.get("report_trivial"),
                                                               "report_trivial") is not None,
                    "within": within, "mark": mark}

        cells = [(ROW_LABELS.get(env, env), [cell(records[(env, m)], env)
                                             for m in main_metrics]) for env in envs]
        extra_cells = [(ROW_LABELS.get(env, env), [cell(records[(env, m)], env)
                                                    for m in extra_metrics]) for env in envs]
        readings_cells = [(ROW_LABELS.get(env, env), [cell(records[(env, m)], env)
                                                       for m in READINGS]) for env in envs]
        beside = target is not None  # the target's number beside ours
        main_head = [""]
        for c in cells[0][1]:
            main_head += ([f"{c['label']} (ours)", "(report)"] if beside and c["metric"] not in
                          others else [c["label"]])
        main_rows = []
        for label, row_cells in cells:
            flat = [label]
            for c in row_cells:
                flat.append(f"{c['ours']} {c['mark']}" if c["mark"] else c["ours"])
                if beside and c["metric"] not in others:
                    flat.append(c["report"])
            main_rows.append(flat)
        where = ""
        if target is not None and not _in_target(block):
            where = " (not in the report)" if target.get("shipped") else " (not in the target)"
        extra_head = [""] + [c["label"] for c in extra_cells[0][1]]
        extra_rows = [[label] + [c["ours"] for c in row_cells]
                      for label, row_cells in extra_cells]
        readings_head = [""] + [c["label"] for c in readings_cells[0][1]]
        readings_rows = [[label] + [c["ours"] for c in row_cells]
                         for label, row_cells in readings_cells]
        notes = [setting_note(block), cut_note(block, beside),
                 comparable_note(block, calibration)]
        blocks.append({"number": int(number), "algorithm": algorithm, "lake": lake,
                       "title": _title(number, algorithm, lake, int(block["of"].max()), where),
                       "target": beside,
                       "note": " ".join(n for n in notes if n),
                       "main": (main_head, main_rows),
                       "readings": (readings_head, readings_rows),
                       "extra": (extra_head, extra_rows), "cells": cells,
                       "readings_cells": readings_cells, "extra_cells": extra_cells})
    return blocks


def tables_preamble(tables: pd.DataFrame, calibration: dict | None = None) -> list[str]:
    """The lines above the tables: :func:`headline`, then, with a calibration (``calibration``,
    default: the one :func:`build_tables` kept with ``tables``), the baseline and ceiling
    beside it (:func:`headline_context`), and, when the report has numbers here,
    :func:`within_ci_legend` and the reading (:func:`frozenlab.report.reading.reading`).
    None (an empty list) for tables with no target."""
    if target_of(tables) is None:  # nothing to compare with: no headline
        return []
    calibration = _calibration(tables, calibration)
    lines = [headline(tables)]
    context = headline_context(calibration)
    if context:
        lines.append(context)
    if headline_counts(tables)["numbers"]:
        lines.append(within_ci_legend())
        lines += reading(tables, calibration)
    return lines


def tables_markdown(tables: pd.DataFrame, level: int = 3, *,
                    blocks: list[dict] | None = None, calibration: dict | None = None,
                    preamble: list[str] | None = None) -> str:
    """The headline, its context and the legend (:func:`tables_preamble`), then each table
    twice: the report's layout (ours, marked, beside the report's number), then the extra
    columns. ``blocks`` and ``preamble``: :func:`table_blocks` and :func:`tables_preamble` of
    ``tables``, if already made; ``calibration``: as for :func:`tables_preamble`."""
    if preamble is None:
        preamble = tables_preamble(tables, calibration)
    out = [line for text in preamble for line in (text, "")]
    for block in table_blocks(tables, calibration) if blocks is None else blocks:
        out.append(f"{'#' * level} {block['title']}\n")
        if block.get("note"):
            out.append(f"{block['note']}\n")
        for part in PARTS:
            head, rows = block[part]
            out.append(_md_row(head))
            out.append(_md_row(["---"] * len(head)))
            out.extend(_md_row(r) for r in rows)
            out.append("")
        out.extend(train_lines_markdown(block))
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
            ref = f"report {format_report(reach)}, " if target_of(tables) is not None else ""
            k = round(found["mean"] * found["of"]) if math.isfinite(found["mean"]) else 0
            parts.append(f"{env} {_num(reach['mean'], 'ratio_reaching')} "
                         f"({ref}correct {k}/{found['of']})")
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
