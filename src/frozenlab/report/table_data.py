"""Tables 1-6 of the report as numbers: one tidy table, one row per (table, environment,
metric), our mean and 95% bootstrap interval over seeds beside the report's single-run number.

:func:`build_tables` makes it from the results table (one row per run). Each of the report's
numbers sits on the row it is compared with: its ratio of reaching; its ratio of falling, or
our falling + cut in a table where episodes are cut (:func:`falling_compared`); its episode
number, a plateau read off training plots, on episodes to stable reaching (the two greedy
readings, first correct and correct to the end, are rows beside it); its episode length. Each
is marked inside or outside our interval (``report_within_ci``, the rule of
:func:`frozenlab.metrics.within_interval`), within or outside the middle 95% of our single runs
(``report_within_runs``), trivial or not (``report_trivial``: a length at the shortest path,
which any converged policy gives) and comparable or not (``report_comparable``: the calibration
finds no setting that honours the report's protocol, or the results lack the metric).
:func:`headline_counts` counts the marks as the headline does, :func:`within_ci_count` the raw
marks. Printing the table is :mod:`frozenlab.report.tables`' job, reading it
:mod:`frozenlab.report.reading`'s.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import metrics
from ..calibration_target import EPISODE_NUMBER, Target
from ..metrics import RUNS_SHARE, aggregate, bootstrap_ci, within_interval, within_runs
from ..study.groups import gated_values
from .calibration_file import keep, not_comparable
from .columns import flags, is_missing, ordered
from .reference import (
    ALGORITHMS,
    ENVIRONMENTS,
    LAKES,
    TABLE_COLUMNS,
    is_shipped,
    resolve_target,
    table_number,
    target_row,
)

__all__ = [
    "MAIN_METRICS",
    "EXTRA_METRICS",
    "READINGS",
    "OLD_READING",
    "METRIC_LABELS",
    "RATIOS",
    "CONDITIONAL",
    "table_keys",
    "cell_values",
    "falling_compared",
    "TABLE_COLUMNS_OUT",
    "build_tables",
    "RUNS_SHARE",
    "within_value",
    "within_ci_count",
    "headline_counts",
    "parse_value_counts",
]

#: The readings of the report's "episode number" (docs/design.md, "Metrics"): the onset of the
#: plateau of reaching, the one the report's numbers are compared with, then shown beside it
#: the change point of the cumulative falls (its cross-check), the two greedy readings and the
#: old last-passage reading, episodes to stable reaching.
READINGS = ("episodes_to_plateau", "falls_change_point", "first_correct",
            "episodes_to_correct", "episodes_to_stable")
#: The old reading, compared with the report's episode number where the runs lack the plateau
#: (stored before it, with binned curves only: nothing to read it from).
OLD_READING = "episodes_to_stable"
#: The rows of the report's layout, in its order: the report's four numbers are compared with
#: ``ratio_reaching``, ``ratio_falling`` (or ``ratio_falling_cut`` in a table where episodes
#: are cut, :func:`falling_compared`), ``episodes_to_plateau`` and ``final_path_length``.
MAIN_METRICS = ("ratio_reaching", "ratio_falling", "ratio_falling_cut", *READINGS,
                "final_path_length")
#: The columns the report lacked.
EXTRA_METRICS = ("ratio_timeout", "ratio_reaching_late", "first_success", "episodes_to_optimal",
                 "success_probability", "found_correct", "correct_late")
METRIC_LABELS = {
    **TABLE_COLUMNS,
    "ratio_falling_cut": "ratio of falling + cut",
    "episodes_to_plateau": "episodes to the plateau",
    "falls_change_point": "change point of the falls",
    "episodes_to_stable": "episodes to stable reaching (old reading)",
    "first_correct": "first correct greedy policy",
    "episodes_to_correct": "correct to the end",
    "ratio_timeout": "ratio of cut episodes",
    "ratio_reaching_late": "reaching, last 10%",
    "first_success": "first success",
    "episodes_to_optimal": "episodes to optimal policy",
    "success_probability": "final success probability",
    "found_correct": "seeds with a correct policy",
    "correct_late": "greedy correct, last half",
}
#: Metrics shown as percentages.
RATIOS = {"ratio_reaching", "ratio_falling", "ratio_falling_cut", "ratio_timeout",
          "ratio_reaching_late", "success_probability", "found_correct", "correct_late"}
#: Metrics a seed may lack (a never): the table shows how many seeds have one ("k/n seeds");
#: each is kept only for the runs its gate says (:data:`frozenlab.metrics.CONDITIONAL`).
CONDITIONAL = metrics.CONDITIONAL
#: Summary keys added together, each set with the key that marks it: a run whose summary has
#: the marker has them all; a run made before has none, and its cell shows "no data" for them,
#: not "never".
_NEW_KEYS = {"first_correct": "stable_window", "episodes_to_stable": "stable_window",
             "ratio_reaching_late": "stable_window", "episodes_to_plateau": "plateau_window",
             "falls_change_point": "plateau_window"}
_NEW_MARKER = "stable_window"
#: The cut share of a run: ``ratio_cut``, or in studies made before it, ``ratio_timeout``.
_CUT_COLUMNS = ("ratio_cut", "ratio_timeout")


def table_keys(results: pd.DataFrame, report_numbers: bool = True
               ) -> list[tuple[int, str, str]]:
    """``(number, algorithm, lake)`` of every table the results fill, algorithm by algorithm
    and lake by lake. ``report_numbers``: the report's numbers 1-6 for its cells, then 7, 8, ...
    for other algorithms or lakes in the study; else 1, 2, ... in that order."""
    keys, extra = [], 7 if report_numbers else 1
    lakes = ordered(results["lake"], LAKES)
    for algorithm in ordered(results["algorithm"], ALGORITHMS):
        for lake in lakes:
            if not ((results["algorithm"] == algorithm) & (results["lake"] == lake)).any():
                continue
            number = table_number(algorithm, lake) if report_numbers else None
            if number is None:
                number, extra = extra, extra + 1
            keys.append((number, algorithm, lake))
    return sorted(keys)


def cell_values(results: pd.DataFrame, algorithm: str, lake: str, environment: str,
                metric: str) -> tuple[np.ndarray, int]:
    """The per-seed values one table cell averages (NaN where a seed has none) and the number of
    seeds in the cell. Episode length, episodes to correct and episodes to optimal are kept
    only for the seeds that found a correct (optimal) policy; ``found_correct`` is 0/1;
    ``ratio_falling_cut`` is each seed's ratio of falling plus its ratio of cut episodes."""
    rows = results[(results["algorithm"] == algorithm) & (results["lake"] == lake)
                   & (results["environment"] == environment)]
    return _values(rows, metric)


def _cut_column(rows: pd.DataFrame) -> str | None:
    return next((c for c in _CUT_COLUMNS if c in rows.columns), None)


def _numbers(rows: pd.DataFrame, column: str) -> np.ndarray:
    return pd.to_numeric(rows[column], errors="coerce").to_numpy(dtype=float)


def _has_data(rows: pd.DataFrame, metric: str) -> bool:
    """Whether the runs ``rows`` carry ``metric`` at all: its column (for falling + cut, the
    ratio of falling and a cut column), and for the readings added with ``stable_window``
    that key in every run. A cell without data shows "no data", never "never"."""
    if metric == "ratio_falling_cut":
        return "ratio_falling" in rows.columns and _cut_column(rows) is not None
    if metric not in rows.columns:
        return False
    if metric in _NEW_KEYS:
        marker = _NEW_KEYS[metric]
        return marker in rows.columns and not rows[marker].isna().any()
    return True


def _values(rows: pd.DataFrame, metric: str) -> tuple[np.ndarray, int]:
    """:func:`cell_values` of the cell whose runs are ``rows`` (all NaN without data)."""
    n = len(rows)
    if n == 0 or not _has_data(rows, metric):
        return np.full(n, math.nan), n
    if metric in ("found_correct", "found_optimal"):
        return flags(rows[metric]).astype(float), n
    if metric == "ratio_falling_cut":
        cut = _cut_column(rows)
        assert cut is not None  # _has_data
        return _numbers(rows, "ratio_falling") + _numbers(rows, cut), n
    return gated_values(rows, metric), n


def falling_compared(cut_shares) -> str:
    """The row the report's ratio of falling is compared with, from the cut shares of a
    table's runs (per seed) or rows (per mean): ``ratio_falling_cut`` when any episode was cut
    (the report's episodes end at the goal or in a hole, so its reaching + falling = 1 while
    ours is reaching + falling + cut = 1), else ``ratio_falling``."""
    shares = np.asarray(cut_shares, dtype=float)
    shares = shares[np.isfinite(shares)]
    return "ratio_falling_cut" if shares.size and shares.max() > 0 else "ratio_falling"


#: The columns of :func:`build_tables` (and of tables.csv), in order.
TABLE_COLUMNS_OUT = ("table", "algorithm", "lake", "environment", "metric", "label", "mean",
                     "low", "high", "n", "of", "has_data", "report", "report_never",
                     "report_trivial", "report_comparable", "report_within_ci",
                     "report_within_runs", "value_counts", "setting", "settings")


def _settings(rows: pd.DataFrame) -> tuple[str | None, int]:
    """The setting label the runs share (None if they have several, or no ``setting``
    column) and how many distinct settings they pool (0 without a ``setting`` column)."""
    if "setting" not in rows.columns:
        return None, 0
    labels = list(dict.fromkeys(str(v) for v in rows["setting"] if not is_missing(v)))
    return (labels[0] if len(labels) == 1 else None), len(labels)


def _shown(values) -> str:
    """Distinct values as text, joined by "/" ("" for none)."""
    seen = sorted({float(v) for v in pd.to_numeric(pd.Series(list(values)), errors="coerce")
                   if math.isfinite(v)})
    return "/".join(f"{v:g}" for v in seen)


def _labels(rows: pd.DataFrame) -> dict[str, str]:
    """The metric labels of a table whose runs are ``rows``: the stable reading with its window
    W and level q (the runs' ``stable_window`` and ``stable_level``), the cut share with the
    cap or step limit that cut its episodes."""
    labels = dict(METRIC_LABELS)
    if _NEW_MARKER in rows.columns and "stable_level" in rows.columns:
        w, q = _shown(rows[_NEW_MARKER]), _shown(rows["stable_level"])
        if w and q:
            labels["episodes_to_stable"] = (f"episodes to stable reaching (old reading, W={w}, "
                                            f"q={q})")
    if "plateau_window" in rows.columns and "plateau_level" in rows.columns:
        w, q = _shown(rows["plateau_window"]), _shown(rows["plateau_level"])
        if w and q:
            labels["episodes_to_plateau"] += f" (W={w}, q′={q})"
    for column, what in (("step_cap", "cap"), ("max_steps", "limit")):
        bound = _shown(rows[column]) if column in rows.columns else ""
        if bound:
            labels["ratio_timeout"] += f" ({what} {bound} moves)"
            break
    return labels


def _shortest(rows: pd.DataFrame) -> float | None:
    """The shortest path of the cell's lake (its runs' ``shortest_path_length``), or None
    when they have none or disagree."""
    if "shortest_path_length" not in rows.columns:
        return None
    values = {float(v) for v in _numbers(rows, "shortest_path_length") if math.isfinite(v)}
    return values.pop() if len(values) == 1 else None


def _value_counts(values: np.ndarray) -> str | None:
    """The seeds' whole-number values and how many seeds have each, ``"18:17;20:2;22:1"`` in
    increasing order (None when a value is not a whole number, or there is none)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0 or not np.all(finite == np.round(finite)):
        return None
    distinct, counts = np.unique(finite, return_counts=True)
    return ";".join(f"{v:g}:{c}" for v, c in zip(distinct, counts, strict=True))


def parse_value_counts(text) -> dict[float, int]:
    """A ``value_counts`` entry (:func:`build_tables`) as ``{value: seeds}``; empty for a
    missing one. Refuses anything else, naming the column."""
    if is_missing(text) or text == "":
        return {}
    try:
        pairs = [part.split(":") for part in str(text).split(";")]
        return {float(v): int(c) for v, c in pairs}
    except ValueError:
        raise ValueError(f"value_counts: expected 'value:seeds;...', got {text!r}") from None


def build_tables(results: pd.DataFrame, calibration: dict | None = None, *,
                 target: Target | str | None = "report") -> pd.DataFrame:
    """One row per (table, environment, metric), columns :data:`TABLE_COLUMNS_OUT`:

    - ``table, algorithm, lake, environment, metric, label``: which cell;
    - ``mean, low, high``: our mean over seeds and its 95% bootstrap interval; ``n`` counts the
      seeds with a value, ``of`` the seeds run (episode length and episodes to correct: only
      the seeds that found a correct policy have one; the stable and first-correct readings:
      the seeds that ever had one); ``has_data``: whether the results carry the metric (a study
      made before a metric existed has none: "no data");
    - ``report``: the report's number (NaN if it has none or says never) on the row it is
      compared with: ratio of reaching, ratio of falling (ratio of falling + cut in a table
      where episodes are cut, :func:`falling_compared`), episodes to stable reaching (its
      episode number, read off training plots: a plateau of behaviour), final path length
      (its episode length); ``report_never``: True where it says never;
    - ``report_trivial``: True where the report's number is one any converged policy gives (an
      episode length equal to the lake's shortest path, ``shortest_path_length`` of the runs;
      False when they do not say), False for its other numbers and its nevers, None where
      there is no report number;
    - ``report_comparable``: False where the cell cannot be compared with the report, None
      where there is no report number, else True. Not comparable: the cell has no data, or its
      (lake, algorithm) is in ``calibration``'s ``not_comparable`` (no setting of the grid
      honours the report's protocol). Its marks are still computed where there is data; the
      headline counts it as not matched (:func:`headline_counts`);
    - ``report_within_ci``: True when our interval holds the report's number (``low <= report
      <= high``), or, where it says never, when 0 lies in the bootstrap interval of the share
      of seeds that have a value (:func:`frozenlab.metrics.within_interval`);
      ``report_within_runs``: when it lies within the middle 95% of our single runs, or, where
      it says never, when one of our seeds has none either (:func:`frozenlab.metrics.within_runs`);
      both None where there is no report number or no data;
    - ``value_counts``: for the final path length, the seeds' lengths and how many have each
      (``"18:17;20:2"``; :func:`parse_value_counts`), else None;
    - ``setting``: the setting label the cell's runs share (None when they pool several, or the
      results have no ``setting`` column); ``settings``: how many settings they pool (0 without
      a ``setting`` column).

    ``target``: what the report's numbers are (:func:`frozenlab.report.reference.resolve_target`:
    ``"report"``, the default, the report's Tables 1-6, numbered as the report numbers them;
    a target file or :class:`~frozenlab.calibration_target.Target`, its rows, the tables
    numbered 1, 2, ...; ``"none"`` or None, no comparison: every ``report`` NaN and every mark
    None). ``attrs["target"]`` keeps what the report prints of it (``shipped``, ``source``),
    None without one.

    ``calibration``: the calibration's summary of the study these results are
    (:func:`frozenlab.report.calibration_file.load_calibration` for the built-in ``report``
    study), or None; it is checked, and what the tables use of it
    (:func:`~frozenlab.report.calibration_file.table_part`) is kept in the frame's
    ``attrs["calibration"]`` for the headline (:func:`frozenlab.report.tables.tables_preamble`)
    and the reading."""
    if not isinstance(results, pd.DataFrame):
        raise ValueError(f"results: expected a pandas DataFrame, got {type(results).__name__}")
    missing = [c for c in ("algorithm", "lake", "environment") if c not in results.columns]
    if missing:
        raise ValueError(f"results: missing the column(s) {', '.join(missing)}")
    excluded = not_comparable(calibration)
    target = resolve_target(target)
    shipped = is_shipped(target)
    no_row: dict[str, float] = dict.fromkeys(
        ("ratio_reaching", "ratio_falling", EPISODE_NUMBER, "final_path_length"), math.nan)
    rows = []
    cells = {key: group for key, group in
             results.groupby(["algorithm", "lake", "environment"], sort=False)}
    for number, algorithm, lake in table_keys(results, report_numbers=shipped):
        table_runs = results[(results["algorithm"] == algorithm) & (results["lake"] == lake)]
        cut = _cut_column(table_runs)
        falling = falling_compared([] if cut is None else _numbers(table_runs, cut))
        # the report's episode number: the plateau's onset, or the old reading where these
        # runs cannot give it
        episode = READINGS[0] if _has_data(table_runs, READINGS[0]) else OLD_READING
        compared = {"ratio_reaching": "ratio_reaching", falling: "ratio_falling",
                    episode: EPISODE_NUMBER, "final_path_length": "final_path_length"}
        labels = _labels(table_runs)
        for environment in ordered(table_runs["environment"], ENVIRONMENTS):
            found = target_row(target, algorithm, lake, environment)
            in_report = found is not None
            ref = no_row if found is None else found
            cell = cells.get((algorithm, lake, environment))
            if cell is None:  # keys that groupby spells otherwise (not strings, missing)
                cell = table_runs[table_runs["environment"] == environment]
            setting, n_settings = _settings(cell)
            shortest = _shortest(cell)
            for metric in MAIN_METRICS + EXTRA_METRICS:
                values, _ = _values(cell, metric)
                has_data = _has_data(cell, metric)
                agg = aggregate(values.tolist())
                key = compared.get(metric) if in_report else None
                report = math.nan if key is None else ref[key]
                never = key is not None and math.isnan(report)
                trivial = comparable = within = runs = None
                if key is not None:
                    trivial = bool(metric == "final_path_length" and not never
                                   and shortest is not None and report == shortest)
                    comparable = has_data and (lake, algorithm) not in excluded
                    if has_data:
                        within, runs = _marks(report, values, agg, never)
                rows.append({
                    "table": number, "algorithm": algorithm, "lake": lake,
                    "environment": environment, "metric": metric,
                    "label": labels[metric], **agg, "has_data": has_data,
                    "report": report, "report_never": never, "report_trivial": trivial,
                    "report_comparable": comparable, "report_within_ci": within,
                    "report_within_runs": runs,
                    "value_counts": (_value_counts(values) if metric == "final_path_length"
                                     else None),
                    "setting": setting, "settings": n_settings,
                })
    frame = pd.DataFrame(rows, columns=list(TABLE_COLUMNS_OUT))
    for column in ("report_trivial", "report_comparable", "report_within_ci",
                   "report_within_runs"):
        frame[column] = frame[column].astype(object)
    if calibration is not None:
        frame.attrs["calibration"] = keep(calibration)
    frame.attrs["target"] = None if target is None else {
        "shipped": shipped, "source": target.source.get("source") or target.where}
    return frame


def _marks(report: float, values: np.ndarray, agg: dict, never: bool) -> tuple[bool, bool]:
    """``report_within_ci`` and ``report_within_runs`` of the report's number (NaN and
    ``never`` True: its never) against the seeds' ``values`` and their aggregate ``agg``."""
    if never:
        _, share_low, _ = bootstrap_ci(np.isfinite(values).astype(float))
        within = within_interval(None, agg["low"], agg["high"], share_low=share_low,
                                 count=int(agg["n"]))
        return within, within_runs(None, values)
    return (within_interval(report, agg["low"], agg["high"]), within_runs(report, values))


def within_value(value, where: str = "report_within_ci") -> bool | None:
    """A ``report_within_ci`` (or ``report_within_runs``, ``report_trivial``,
    ``report_comparable``) entry as True, False or None, also as read back from a CSV
    (``"True"``, ``"False"``, empty); anything else is refused naming ``where``."""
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
    have a mark there (rows whose ``report_within_ci`` is not None: 72 for the built-in study,
    18 rows × 4 numbers, less those without data). ``column="report_within_runs"`` counts
    those within the middle 95% of our single runs instead. The raw marks: the headline's
    counts, which leave the trivial numbers apart and count a cell that is not comparable as
    not matched, are :func:`headline_counts`."""
    _check_tables(tables, column)
    marks = [within_value(v, column) for v in tables[column]]
    return sum(m is True for m in marks), sum(m is not None for m in marks)


def _check_tables(tables, *columns: str) -> None:
    if not isinstance(tables, pd.DataFrame):
        raise ValueError(f"tables: expected a pandas DataFrame, got {type(tables).__name__}")
    for column in columns:
        if column not in tables.columns:
            raise ValueError(f"tables: missing the column {column} (make it with "
                             "build_tables)")


def headline_counts(tables: pd.DataFrame) -> dict[str, int]:
    """The headline's counts over the report's numbers in ``tables`` (:func:`build_tables`, or
    tables.csv read back), those rows whose ``report_trivial`` is True or False:

    - ``numbers``: all of them; ``trivial``: those any converged policy gives (True);
      ``informative``: the others (False; the report's nevers among them);
    - ``runs`` and ``ci``: informative numbers within the middle 95% of our single runs
      (``report_within_runs``) and inside our 95% intervals (``report_within_ci``), counting
      only comparable cells: one that is not comparable is not matched;
    - ``not_comparable``: informative numbers whose cell is not comparable;
    - ``trivial_runs``, ``trivial_ci``: the same two counts over the trivial numbers."""
    _check_tables(tables, "report_trivial", "report_comparable", "report_within_ci",
                  "report_within_runs")
    keys = ("numbers", "trivial", "informative", "runs", "ci", "not_comparable", "trivial_runs",
            "trivial_ci")
    out: dict[str, int] = dict.fromkeys(keys, 0)
    for row in tables.to_dict("records"):
        trivial = within_value(row["report_trivial"], "report_trivial")
        if trivial is None:
            continue
        comparable = within_value(row["report_comparable"], "report_comparable") is True
        runs = comparable and within_value(row["report_within_runs"], "report_within_runs")
        ci = comparable and within_value(row["report_within_ci"], "report_within_ci")
        prefix = "trivial_" if trivial else ""
        out["numbers"] += 1
        out["trivial" if trivial else "informative"] += 1
        out[prefix + "runs"] += bool(runs)
        out[prefix + "ci"] += bool(ci)
        out["not_comparable"] += (not trivial) and not comparable
    return out
