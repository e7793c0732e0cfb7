"""The lines under a table's title (:func:`frozenlab.report.tables.table_blocks`): the setting
its runs share, that its falling is falling + cut where episodes are cut, and which of its
numbers cannot be compared with the report, and why; and the marks a cell carries."""

from __future__ import annotations

import pandas as pd

from .calibration_file import not_comparable
from .columns import is_missing
from .reference import ROW_LABELS
from .table_data import falling_compared, within_value

__all__ = ["INSIDE_MARK", "OUTSIDE_MARK", "NOT_COMPARABLE_MARK", "setting_note", "falling_row",
           "cut_note", "comparable_note"]

#: The marks beside our number: the report's number within or outside the middle 95% of our
#: single runs, or its cell not comparable with the report.
INSIDE_MARK, OUTSIDE_MARK, NOT_COMPARABLE_MARK = "✓", "✗", "n/c"


def setting_note(block: pd.DataFrame) -> str:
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
        return "" if label == "default" else f"Setting: {label}."
    if pooled > 1:
        return (f"Each row pools the runs of several settings (up to {pooled}); the best "
                "setting per lake, environment and algorithm is listed separately.")
    return ""


def falling_row(block: pd.DataFrame) -> str:
    """The falling row a table shows in the report's layout: :func:`falling_compared` of its
    rows' mean cut shares (any cut: falling + cut)."""
    cut = block.loc[block["metric"] == "ratio_timeout", "mean"]
    return falling_compared(pd.to_numeric(cut, errors="coerce").to_numpy(dtype=float))


def cut_note(block: pd.DataFrame, compared: bool = True) -> str:
    """The line saying that the table's falling is falling + cut, and why ("" if nothing is
    cut); ``compared``: whether the tables compare with a target (else only that episodes are
    cut)."""
    if falling_row(block) != "ratio_falling_cut":
        return ""
    cut = block[block["metric"] == "ratio_timeout"]
    shares = pd.to_numeric(cut["mean"], errors="coerce").fillna(0.0).to_numpy(dtype=float)
    worst = float(shares.max())
    where = str(cut["environment"].iloc[int(shares.argmax())])
    if not compared:
        return (f"Episodes are cut here (up to {100 * worst:.1f}% of a row's episodes, "
                f"{ROW_LABELS.get(where, where)}): reaching + falling + cut = 1.")
    return (f"Episodes are cut here (up to {100 * worst:.1f}% of a row's episodes, "
            f"{ROW_LABELS.get(where, where)}): the report's episodes end only at the goal or "
            "in a hole (its reaching + falling = 1), ours at the goal, in a hole or at the cut "
            "(reaching + falling + cut = 1), so its ratio of falling is compared with our "
            "ratio of falling + cut.")


def comparable_note(block: pd.DataFrame, calibration: dict | None) -> str:
    """The lines saying which of the table's report numbers cannot be compared, and why."""
    targets = block[[within_value(v, "report_comparable") is not None
                     for v in block["report_comparable"]]]
    lost = targets[[within_value(v, "report_comparable") is False
                    for v in targets["report_comparable"]]]
    if lost.empty:
        return ""
    notes = []
    no_data = lost[[within_value(v, "has_data") is False for v in lost["has_data"]]]
    if not no_data.empty:
        names = ", ".join(dict.fromkeys(str(v) for v in no_data["label"]))
        notes.append(f"No data for {names}: these runs were made before it was defined "
                     "(the cells count as not matched).")
    if len(no_data) < len(lost):
        key = (str(block["lake"].iloc[0]), str(block["algorithm"].iloc[0]))
        why = not_comparable(calibration).get(key, "the calibration lists this lake and "
                                                   "algorithm as not comparable")
        notes.append(f"Not comparable with the report ({NOT_COMPARABLE_MARK}): {why}. Its "
                     "numbers are shown, and count as not matched.")
    return " ".join(notes)
