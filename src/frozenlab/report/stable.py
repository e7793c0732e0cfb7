"""The behavioural reading of the report's "episode number", and how much it depends on its two
choices: :func:`frozenlab.metrics.episodes_to_stable` (the first episode count from which the
share of reaching over the last W episodes stays at least q to the end of training) for every
W in :data:`WINDOWS` and q in :data:`LEVELS`, per (lake, algorithm, environment), from the
stored per-episode outcomes of a study that keeps full traces (``traces = "full"``).

- :func:`run_outcomes`: the stored outcomes of the runs that keep them.
- :func:`sensitivity`: the tidy table (one row per cell, window and level: the median over the
  seeds that reach it, how many never do, the report's episode number).
- :func:`section`: the report's section (a cell per row, a column per (W, q)).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..calibration_target import Target
from ..metrics import STABLE_LEVEL, STABLE_WINDOW, episodes_to_stable
from .columns import ordered
from .reference import ALGORITHMS, ENVIRONMENTS, LAKES, resolve_target, target_row
from .sections import Section, Table
from .style import algorithm_label

__all__ = ["WINDOWS", "LEVELS", "SECTION", "run_outcomes", "report_episode_number",
           "sensitivity", "section"]

#: The windows (episodes) and levels (shares of reaching) the sensitivity table crosses.
WINDOWS = (50, 100, 200)
LEVELS = (0.7, 0.8, 0.9)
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
    value = row["episodes_to_stable"]
    return True, None if math.isnan(value) else value


def sensitivity(results: pd.DataFrame, outcomes: dict[str, np.ndarray],
                windows=WINDOWS, levels=LEVELS,
                target: Target | str | None = "report") -> pd.DataFrame:
    """One row per (lake, algorithm, environment, window, level) over the runs of ``results``
    whose ``outcomes`` are given: ``seeds`` (runs), ``median`` (of
    :func:`~frozenlab.metrics.episodes_to_stable` over the seeds that reach it; NaN if none
    does), ``never`` (seeds that do not), and the report's episode number (``report``: NaN where
    the report has no such row or says never; ``report_never`` True where it says never;
    ``target``: whose episode number, as for :func:`report_episode_number`, "none" for none).
    Empty when no run's outcomes are given."""
    columns = ["lake", "algorithm", "environment", "window", "level", "seeds", "median",
               "never", "report", "report_never"]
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
                for window in windows:
                    for level in levels:
                        found = [episodes_to_stable(t, window, level) for t in traces]
                        values = [v for v in found if v is not None]
                        out.append({"lake": lake, "algorithm": algorithm, "environment": env,
                                    "window": int(window), "level": float(level),
                                    "seeds": len(found),
                                    "median": float(np.median(values)) if values else math.nan,
                                    "never": len(found) - len(values),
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
        f"W {w}, q {q:g}" + (" (default)" if (w, q) == (STABLE_WINDOW, STABLE_LEVEL) else "")
        for w, q in combos]
    rows = []
    cells: dict[tuple, dict] = {}
    for r in table.to_dict("records"):
        cells.setdefault((r["lake"], r["algorithm"], r["environment"]), {})[
            r["window"], r["level"]] = r
    for (lake, algorithm, env), by in cells.items():
        first = next(iter(by.values()))
        report = ("never" if first["report_never"] else "—" if not math.isfinite(
            first["report"]) else f"{first['report']:,.0f}")
        rows.append([lake, algorithm_label(algorithm), env] + ([report] if compared else []) + [
            _cell(by[c]["median"], int(by[c]["never"]), int(by[c]["seeds"])) for c in combos])
    text = [
        "The report reads its episode number off training plots, where \"the number of falls "
        "stabilizes\". Its behavioural reading here: the smallest episode count e ≥ W such "
        "that, for every episode i ≥ e, at least a share q of episodes i−W+1 … i reached the "
        "goal; never when the last window falls short. The tables use W = "
        f"{STABLE_WINDOW} and q = {STABLE_LEVEL:g}; this table shows the same reading for "
        f"W ∈ {{{', '.join(map(str, WINDOWS))}}} and "
        f"q ∈ {{{', '.join(f'{q:g}' for q in LEVELS)}}}: "
        "each cell the median over the seeds that reach it, and how many seeds never do.",
    ]
    return Section(SECTION, "stable_sensitivity", [*text, Table("", head, rows)],
                   data=table.replace({math.nan: None}).to_dict("records"))
