"""``frozenlab results DIR``: a study's results grouped by setting, each metric's mean over the
group's runs (seeds) with its 95% bootstrap interval (:func:`frozenlab.metrics.bootstrap_ci`,
the report's), as a terminal table, JSON or CSV.

The rows are read by :func:`frozenlab.study.load_results`; :func:`group_rows` makes the table
from them (one dict per group: the grouping columns, ``runs``, then per metric ``<metric>_mean``,
``_low``, ``_high`` and ``_n``, the runs with a value). Grouped by setting (the default), each
row also has ``train``, the ``frozenlab train`` line that computes its run of its first seed
(:func:`add_train_lines`)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ._app import CLIError, StudyDir, app

if TYPE_CHECKING:
    import pandas as pd

#: The default grouping: one group per setting, the seeds of each pooled.
DEFAULT_BY = ("lake", "environment", "algorithm", "setting")  # study.groups.BY_SETTING
#: The metrics, each (name, the summary column it averages, heading, format). ``share_correct``
#: averages ``found_correct`` (the run's greedy policy became correct and stayed so to the end of
#: training); ``episodes_to_correct`` and ``final_path_length`` average the runs that have one
#: (``_n`` counts them), as the report's tables do.
METRICS = (
    ("ratio_reaching", "ratio_reaching", "reaching %", "share"),
    ("ratio_falling", "ratio_falling", "falling %", "share"),
    ("episodes_to_correct", "episodes_to_correct", "episodes to correct", "count"),
    ("final_path_length", "final_path_length", "path length", "length"),
    ("share_correct", "found_correct", "correct %", "share"),
)
_METRIC_COLUMNS = {m[0] for m in METRICS} | {m[1] for m in METRICS}


def parse_by(text: str | None, columns) -> list[str]:
    """``--by``: a comma list of distinct columns of the results, none of them a metric."""
    if text is None:
        return list(DEFAULT_BY)
    names = [part.strip() for part in text.split(",")]
    if not text.strip() or any(not n for n in names):
        raise CLIError(f"--by {text!r}: expected column names joined with ',', e.g. "
                       "lake,algorithm,setting", 2)
    known = list(columns)
    for n in names:
        if n in _METRIC_COLUMNS:
            raise CLIError(f"--by {text!r}: {n!r} is a metric (averaged in each group), not a "
                           "column to group by", 2)
        if n not in known:
            choices = ", ".join(c for c in known if c not in _METRIC_COLUMNS)
            raise CLIError(f"--by {text!r}: unknown column {n!r}; the results have {choices}", 2)
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise CLIError(f"--by {text!r}: column {twice[0]!r} given twice", 2)
    return names


def group_rows(df: pd.DataFrame, by) -> list[dict]:
    """:func:`frozenlab.study.groups.group_rows` of ``df`` by ``by`` over :data:`METRICS`."""
    from ..study.groups import group_rows as groups

    try:
        return groups(df, by, [(name, source) for name, source, _, _ in METRICS])
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def _cell(row: dict, name: str, style: str) -> str:
    """A metric's table cell: the mean, its interval, and the count of runs with a value when
    some have none."""
    mean, low, high, n = (row[f"{name}_{p}"] for p in ("mean", "low", "high", "n"))
    if mean is None:
        text = "never" if name == "episodes_to_correct" else "—"
    elif style == "share":
        text = f"{100 * mean:.1f} [{100 * low:.1f}, {100 * high:.1f}]"
    elif style == "count":
        text = f"{mean:.0f} [{low:.0f}, {high:.0f}]"
    else:
        text = f"{mean:.2f} [{low:.2f}, {high:.2f}]"
    return text if n == row["runs"] else f"{text} ({n}/{row['runs']} runs)"


def add_train_lines(rows: list[dict], cells, df: pd.DataFrame) -> bool:
    """Give each row that is one setting (grouped by lake, environment, algorithm and setting)
    its ``train`` key: the ``frozenlab train`` line of its run of the lowest finished seed
    (:func:`frozenlab.study.resolved.train_line`). False, and no key, for another grouping."""
    from ..study.resolved import train_line

    if not rows or not all(k in rows[0] for k in DEFAULT_BY):
        return False
    by_cell = {tuple(c[k] for k in DEFAULT_BY): c for c in cells}
    first = df.groupby(list(DEFAULT_BY))["seed"].min().to_dict()
    for row in rows:
        key = tuple(row[k] for k in DEFAULT_BY)
        cell = by_cell.get(key)
        row["train"] = (train_line({**cell, "seed": int(first[key])})
                        if cell is not None and key in first else None)
    return True


def _csv(rows: list[dict]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: json.dumps(v) if isinstance(v, list) else ("" if v is None else v)
                         for k, v in row.items()})
    return buffer.getvalue()


@app.command(short_help="A study's results per setting: means and 95% intervals.")
def results(
    directory: StudyDir,
    by: Annotated[str | None, typer.Option(
        "--by", help="Columns to group by, joined with ',' (any column of "
                     "frozenlab.study.load_results but the metrics, e.g. lake,algorithm or "
                     "algorithm,epsilon.kind). [default: lake,environment,algorithm,setting]",
        show_default=False)] = None,
    json_out: Annotated[bool, typer.Option(
        "--json", help="Print the rows as a JSON list: the grouping columns, runs, then each "
                       "metric's _mean, _low, _high (95% bootstrap interval) and _n.")] = False,
    csv_out: Annotated[bool, typer.Option(
        "--csv", help="Print the same rows as CSV.")] = False,
) -> int:
    """A study's results as a table: per group of runs (by default, per setting: the seeds of a
    lake, environment, algorithm and setting), the mean of the ratio of reaching, the ratio of
    falling, the episodes to a correct policy, the final path length and the share of runs that
    found a correct policy, each with its 95% bootstrap interval over the group's runs.

    Episodes to a correct policy and the final path length average the runs that have one, with
    their count when some have none. An unfinished study shows its finished runs."""
    from ..study.load import load_results
    from ..study.store import load_study
    from ..study_dir import check_study_dir

    if json_out and csv_out:
        raise CLIError("--json, --csv: give one of them", 2)
    try:
        path = check_study_dir(Path(directory))
        study = load_study(path)
        df = load_results(path)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if not len(df):
        raise CLIError(f"study directory {str(path)!r} holds no finished runs (run 'frozenlab "
                       "run STUDY.toml --out DIR' first)")
    columns = parse_by(by, df.columns)
    rows = group_rows(df, columns)
    lines = add_train_lines(rows, study.get("cells", []), df)
    if json_out:
        typer.echo(json.dumps(rows))
        return 0
    if csv_out:
        typer.echo(_csv(rows), nl=False)
        return 0
    from rich.console import Console
    from rich.table import Table

    total = len(study.get("runs", []))
    # a grouping column of one value is said once, above the table
    same = [c for c in columns if len({json.dumps(row[c]) for row in rows}) == 1]
    shown = [c for c in columns if c not in same] or columns[-1:]
    console = Console()
    if not console.is_terminal:  # a file or a pipe has no width: one line per row
        console = Console(width=1000)
    console.print(f"[bold]{study.get('name')}[/bold] in {path}: {len(df):,} of {total:,} runs "
                  f"finished, by {', '.join(columns)}"
                  + "".join(f"; {c} {rows[0][c]}" for c in same if c not in shown),
                  markup=True, highlight=False)
    console.print("each metric: the mean over a group's runs [its 95% bootstrap interval]",
                  markup=False, highlight=False)
    table = Table(show_header=True, header_style="bold")
    if lines:
        table.add_column("#", justify="right")
    # folded where narrow, never cut ("…"): a label is pasted back as it is
    for col in shown:
        table.add_column(col, overflow="fold")
    table.add_column("runs", justify="right")
    for _, _, heading, _ in METRICS:
        table.add_column(heading, justify="right", overflow="fold")
    for i, row in enumerate(rows, 1):
        table.add_row(*([str(i)] if lines else []), *(str(row[c]) for c in shown),
                      str(row["runs"]),
                      *(_cell(row, name, style) for name, _, _, style in METRICS))
    # rows that wrap (a narrow terminal) are told apart by lines between them
    table.show_lines = console.measure(table).maximum > console.width
    console.print(table)
    if lines:
        console.print("each row's run of its first seed, as one command (--seed for another):",
                      markup=False, highlight=False)
        for i, row in enumerate(rows, 1):
            if row["train"] is not None:
                console.print(f"{i:>{len(str(len(rows)))}}  {row['train']}", markup=False,
                              highlight=False, soft_wrap=True)
    return 0
