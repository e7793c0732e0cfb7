"""The behavioural reading of the report's "episode number", and how much it depends on its two
choices: :func:`frozenlab.metrics.episodes_to_plateau` (the first episode e >= W at which the
share of reaching over the last W episodes reaches q' × the run's plateau) for every W in
:data:`WINDOWS` and q' in :data:`LEVELS`, per (lake, algorithm, environment), with beside it
the change point of the cumulative falls (:func:`frozenlab.metrics.falls_change_point`, the
cross-check, which has no parameter), from the stored per-episode outcomes of a study that
keeps full traces (``traces = "full"``).

- :func:`run_outcomes`: the stored outcomes of the runs that keep them.
- :func:`sensitivity`: the tidy table (one row per cell, window and level: the median over the
  seeds that reach it, how many never do, the median change point, the report's number).
- :func:`section`: the report's section (a cell per row, a column per (W, q')).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..calibration_target import EPISODE_NUMBER, Target
from ..metrics import PLATEAU_LEVEL, PLATEAU_WINDOW, episodes_to_plateau, falls_change_point
from .columns import ordered
from .reference import ALGORITHMS, ENVIRONMENTS, LAKES, resolve_target, target_row
from .sections import Section, Table
from .style import algorithm_label

__all__ = ["WINDOWS", "LEVELS", "SECTION", "run_outcomes", "report_episode_number",
           "sensitivity", "section"]

#: The windows (episodes) and levels (shares of the plateau) the sensitivity table crosses.
WINDOWS = (50, 100, 200)
LEVELS = (0.8, 0.9, 0.95)
#: The section's heading.
SECTION = "The episode number read from behaviour: its sensitivity to the window and level"


def run_outcomes(results: pd.DataFrame, source, directory) -> dict[str, np.ndarray]:
    """The per-episode outcomes of the runs whose trace is stored ({run id: outcomes}), read in
    one pass where the source can (``load_arrays``); runs kept as binned curves are left out
    (their outcomes would have to be trained again). Empty for a source without
    ``load_arrays``."""
    batched = getattr(source, "load_arrays", None)
    if batched is None or results.empty:
        return {}
    arrays = batched(directory, list(results["run_id"]), ["trace.outcome"])
    return {rid: np.asarray(a["trace.outcome"]) for rid, a in arrays.items()
            if a.get("trace.outcome") is not None}


def report_episode_number(algorithm: str, lake: str, environment: str,
                          target: Target | str | None = "report"
                          ) -> tuple[bool, float | None]:
    """Whether the target (:func:`~frozenlab.report.reference.resolve_target`; the report's
    tables by default) has this row, and its episode number there (None: never)."""
    row = target_row(resolve_target(target), algorithm, lake, environment)
    if row is None:
        return False, None
    value = row[EPISODE_NUMBER]
    return True, None if math.isnan(value) else value


def sensitivity(results: pd.DataFrame, outcomes: dict[str, np.ndarray],
                windows=WINDOWS, levels=LEVELS,
                target: Target | str | None = "report") -> pd.DataFrame:
    """One row per (lake, algorithm, environment, window, level) over the runs of ``results``
    whose ``outcomes`` are given: ``seeds`` (runs), ``median`` (of
    :func:`~frozenlab.metrics.episodes_to_plateau` over the seeds that reach it; NaN if none
    does), ``never`` (seeds that do not), ``change_point`` (the median
    :func:`~frozenlab.metrics.falls_change_point` of the seeds that have one; NaN if none), and
    the report's episode number (``report``: NaN where
    the report has no such row or says never; ``report_never`` True where it says never;
    ``target``: whose episode number, as for :func:`report_episode_number`, "none" for none).
    Empty when no run's outcomes are given."""
    columns = ["lake", "algorithm", "environment", "window", "level", "seeds", "median",
               "never", "change_point", "report", "report_never"]
    rows = results[results["run_id"].isin(list(outcomes))]
    if rows.empty:
        return pd.DataFrame(columns=columns)
    target = resolve_target(target)
    out = []
    for lake in ordered(rows["lake"], LAKES):
        for algorithm in ordered(rows["algorithm"], ALGORITHMS):
            for env in ordered(rows["environment"], ENVIRONMENTS):
                cell = rows[(rows["lake"] == lake) & (rows["algorithm"] == algorithm)
                            & (rows["environment"] == env)]
                if cell.empty:
                    continue
                has, number = report_episode_number(algorithm, lake, env, target)
                traces = [outcomes[rid] for rid in cell["run_id"]]
                points = [p for p in map(falls_change_point, traces) if p is not None]
                change = float(np.median(points)) if points else math.nan
                for window in windows:
                    for level in levels:
                        found = [episodes_to_plateau(t, window, level) for t in traces]
                        values = [v for v in found if v is not None]
                        out.append({"lake": lake, "algorithm": algorithm, "environment": env,
                                    "window": int(window), "level": float(level),
                                    "seeds": len(found),
                                    "median": float(np.median(values)) if values else math.nan,
                                    "never": len(found) - len(values),
                                    "change_point": change,
                                    "report": math.nan if number is None else number,
                                    "report_never": bool(has and number is None)})
    return pd.DataFrame(out, columns=columns)


def _cell(median: float, never: int, seeds: int) -> str:
    value = "never" if not math.isfinite(median) else f"{median:,.0f}"
    return value if never == 0 or never == seeds else f"{value} ({never}/{seeds} never)"


def section(table: pd.DataFrame) -> Section | None:
    """The report's section of :func:`sensitivity`'s table; None when it is empty (no stored
    per-episode outcomes: a study kept as binned curves)."""
    if table is None or table.empty:
        return None
    combos = list(dict.fromkeys(zip(table["window"], table["level"], strict=True)))
    compared = bool(table["report_never"].any() or table["report"].notna().any())
    head = ["lake", "algorithm", "environment"] + (["report"] if compared else []) + [
        f"W {w}, q′ {q:g}" + (" (default)" if (w, q) == (PLATEAU_WINDOW, PLATEAU_LEVEL) else "")
        for w, q in combos] + ["change point of the falls"]
    rows = []
    cells: dict[tuple, dict] = {}
    for r in table.to_dict("records"):
        cells.setdefault((r["lake"], r["algorithm"], r["environment"]), {})[
            r["window"], r["level"]] = r
    for (lake, algorithm, env), by in cells.items():
        first = next(iter(by.values()))
        report = ("never" if first["report_never"] else "—" if not math.isfinite(
            first["report"]) else f"{first['report']:,.0f}")
        change = first["change_point"]
        rows.append([lake, algorithm_label(algorithm), env] + ([report] if compared else []) + [
            _cell(by[c]["median"], int(by[c]["never"]), int(by[c]["seeds"])) for c in combos]
            + ["none" if not math.isfinite(change) else f"{change:,.0f}"])
    text = [
        "The report reads its episode number off training plots, where \"the number of falls "
        "stabilizes\": the onset of a plateau. Its behavioural reading here: the first "
        "episode e ≥ W at which the share of reaching over episodes e−W+1 … e reaches q′ × "
        "the run's plateau (its share of reaching over its last max(10% of training, 500) "
        "episodes); never when the plateau is below 5%. A first passage, so training longer "
        "does not move it unless it moves the plateau. The tables use W = "
        f"{PLATEAU_WINDOW} and q′ = {PLATEAU_LEVEL:g}; this table shows the same reading for "
        f"W ∈ {{{', '.join(map(str, WINDOWS))}}} and "
        f"q′ ∈ {{{', '.join(f'{q:g}' for q in LEVELS)}}}: "
        "each cell the median over the seeds that reach it, and how many seeds never do. The "
        "last column is a cross-check with no parameter: the median over the seeds of the "
        "single change point of the cumulative-falls curve (where it lies farthest above its "
        "chord: the kink a reader sees when falls become rare).",
    ]
    return Section(SECTION, "stable_sensitivity", [*text, Table("", head, rows)],
                   data=table.replace({math.nan: None}).to_dict("records"))
