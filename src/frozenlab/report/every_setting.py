"""Every setting of a grid study, side by side: one row per (lake, environment, algorithm,
setting) with the mean and 95% bootstrap interval over its seeds of the numbers a reader
compares settings on, and whether the report's tables show it.

:func:`every_setting` makes the table (one row per setting, wide), :func:`setting_rows` the
same as rows of ``tables.csv`` (one row per setting and metric, the columns of
:func:`frozenlab.report.table_data.build_tables`), :func:`every_setting_markdown` and
:func:`every_setting_html` print it (the HTML one sortable by any column, with a few lines of
inline script, so that ``report.html`` stays one file).
"""

from __future__ import annotations

import math
from html import escape

import pandas as pd

from ..algorithms import LABELS
from ..study.groups import BY_SETTING, group_rows
from .columns import ordered
from .reference import ALGORITHMS, ENVIRONMENTS, LAKES, ROW_LABELS
from .table_data import METRIC_LABELS, RATIOS, TABLE_COLUMNS_OUT, table_keys

__all__ = ["SETTING_METRICS", "every_setting", "setting_rows", "every_setting_markdown",
           "every_setting_html", "SORT_SCRIPT"]

#: The numbers of each setting: seeds with a correct policy, then the report's columns
#: (reaching, falling, the episode number as the episodes to the plateau, the path length) and
#: the episodes to a correct policy; cut episodes where the study cuts any.
SETTING_METRICS = ("found_correct", "ratio_reaching", "ratio_falling", "ratio_timeout",
                   "episodes_to_plateau", "episodes_to_correct", "final_path_length")


def every_setting(results: pd.DataFrame, shown: dict[tuple[str, str], str] | None = None
                  ) -> pd.DataFrame:
    """One row per (lake, environment, algorithm, setting) of ``results``
    (:func:`frozenlab.study.groups.group_rows` grouped by setting, over the
    :data:`SETTING_METRICS` the results have; lakes, environments and algorithms in the
    report's order, settings in grid order): ``runs``, ``shown`` (whether it is the setting
    ``shown[lake, algorithm]`` of the report's tables), and per metric ``<metric>_mean``,
    ``_low``, ``_high`` (95% bootstrap interval over the seeds with a value; NaN for none) and
    ``_n``. Empty without a ``setting`` column."""
    shown = shown or {}
    if "setting" not in results.columns or results.empty:
        return pd.DataFrame(columns=[*BY_SETTING, "runs", "shown"])
    metrics = [(m, m) for m in SETTING_METRICS if m in results.columns]
    rows = group_rows(results.assign(setting=results["setting"].astype(str)), BY_SETTING,
                      metrics)
    table = pd.DataFrame(rows).fillna(math.nan)
    order = {"lake": LAKES, "environment": ENVIRONMENTS, "algorithm": ALGORITHMS}
    for column, known in order.items():  # the report's order, then the study's
        seen = ordered(table[column], known)
        table[f"_{column}"] = [seen.index(v) for v in table[column]]
    table = table.sort_values(["_lake", "_environment", "_algorithm"], kind="stable")
    table = table.drop(columns=[f"_{c}" for c in order]).reset_index(drop=True)
    table.insert(5, "shown", [shown.get((lk, alg)) == st for lk, alg, st in
                              zip(table["lake"], table["algorithm"], table["setting"],
                                  strict=True)])
    return table


def setting_rows(table: pd.DataFrame, results: pd.DataFrame, report_numbers: bool = True
                 ) -> pd.DataFrame:
    """:func:`every_setting`'s ``table`` as rows of ``tables.csv``, for the settings the
    report's tables do not show (those rows are already there): one per (setting, metric), with
    the columns of :data:`~frozenlab.report.table_data.TABLE_COLUMNS_OUT` (the report's
    number and marks empty: the tables compare their shown setting) and ``shown`` False;
    ``report_numbers``: the tables' numbering, as for :func:`~frozenlab.report.table_data.
    table_keys`."""
    numbers = {(alg, lake): n for n, alg, lake in table_keys(results, report_numbers)}
    out = []
    for row in table.to_dict("records"):
        if row["shown"]:
            continue
        for metric in SETTING_METRICS:
            if f"{metric}_mean" not in row:
                continue
            out.append({"table": numbers.get((row["algorithm"], row["lake"])),
                        "algorithm": row["algorithm"], "lake": row["lake"],
                        "environment": row["environment"], "metric": metric,
                        "label": METRIC_LABELS.get(metric, metric),
                        "mean": row[f"{metric}_mean"], "low": row[f"{metric}_low"],
                        "high": row[f"{metric}_high"], "n": row[f"{metric}_n"],
                        "of": row["runs"], "has_data": True, "report": math.nan,
                        "report_never": False, "setting": row["setting"], "settings": 1,
                        "shown": False})
    return pd.DataFrame(out, columns=[*TABLE_COLUMNS_OUT, "shown"])


def _number(row: dict, metric: str) -> str:
    mean = row.get(f"{metric}_mean")
    if mean is None or not math.isfinite(mean):
        return "never" if row.get(f"{metric}_n") == 0 and f"{metric}_n" in row else "—"
    low, high = row[f"{metric}_low"], row[f"{metric}_high"]
    if metric in RATIOS:
        text = f"{100 * mean:.1f}% [{100 * low:.1f}, {100 * high:.1f}]"
    else:
        text = f"{mean:,.4g} [{low:,.4g}, {high:,.4g}]"
    n = row[f"{metric}_n"]
    return text if n == row["runs"] else f"{text} ({n}/{row['runs']})"


def _head(table: pd.DataFrame) -> tuple[list[str], list[str]]:
    metrics = [m for m in SETTING_METRICS if f"{m}_mean" in table.columns]
    return metrics, ["lake", "environment", "algorithm", "setting", "seeds",
                     *(METRIC_LABELS.get(m, m) for m in metrics)]


def _cells(row: dict, metrics: list[str]) -> list[str]:
    setting = row["setting"] + (" (shown)" if row["shown"] else "")
    env, algorithm = str(row["environment"]), str(row["algorithm"])
    return [str(row["lake"]), ROW_LABELS.get(env, env), LABELS.get(algorithm, algorithm),
            setting, str(row["runs"]),
            *(_number(row, m) for m in metrics)]


def every_setting_markdown(table: pd.DataFrame) -> list[str]:
    """The table as Markdown lines (mean [95% interval]; "(k/n)" where only k of n seeds have
    a value; the setting the tables show is marked "(shown)")."""
    metrics, head = _head(table)
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join(["---"] * len(head)) + " |"]
    lines += ["| " + " | ".join(_cells(r, metrics)) + " |" for r in table.to_dict("records")]
    return lines


#: Sorts a table of class ``sortable`` by the column whose header is clicked (again: the other
#: way), on each cell's ``data-sort`` (a number) or else its text.
SORT_SCRIPT = """
document.querySelectorAll("table.sortable th").forEach(function (th, col) {
  th.addEventListener("click", function () {
    var body = th.closest("table").tBodies[0];
    var down = th.dataset.dir !== "down";
    th.dataset.dir = down ? "down" : "up";
    var key = function (tr) {
      var td = tr.children[col], v = td.dataset.sort;
      return v === undefined ? td.textContent : parseFloat(v);
    };
    Array.from(body.rows).sort(function (a, b) {
      var x = key(a), y = key(b);
      if (typeof x === "number" && typeof y === "number") {
        if (isNaN(x)) return 1; if (isNaN(y)) return -1;
        return down ? y - x : x - y;
      }
      return down ? String(y).localeCompare(x) : String(x).localeCompare(y);
    }).forEach(function (tr) { body.appendChild(tr); });
  });
});
"""


def every_setting_html(table: pd.DataFrame) -> str:
    """The table as a sortable HTML table (click a header; :data:`SORT_SCRIPT`), each number
    cell sorting on its mean."""
    metrics, head = _head(table)
    parts = ['<div class="scroll"><table class="sortable every"><thead><tr>']
    parts += [f'<th title="sort">{escape(h)}</th>' for h in head]
    parts.append("</tr></thead><tbody>")
    for row in table.to_dict("records"):
        cells = _cells(row, metrics)
        parts.append('<tr class="shown">' if row["shown"] else "<tr>")
        parts += [f"<td>{escape(c)}</td>" for c in cells[:4]]
        parts.append(f'<td data-sort="{row["runs"]}">{escape(cells[4])}</td>')
        for metric, text in zip(metrics, cells[5:], strict=True):
            mean = row.get(f"{metric}_mean")
            key = "NaN" if mean is None or not math.isfinite(mean) else repr(float(mean))
            parts.append(f'<td data-sort="{key}">{escape(text)}</td>')
        parts.append("</tr>")
    parts.append("</tbody></table></div>")
    return "".join(parts)
