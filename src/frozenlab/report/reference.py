"""The report's own numbers: Tables 1-6 and its claims, read from the shipped
``frozenlab/data/report_tables.json`` (typed in from the ME5406 Deep Learning for Robotics
project report "Project for Part I: The Froze Lake Problem and Variations"; its ``source`` key
says so, and the report this package writes prints it).

Each table cell of the report is one training run with unstated hyperparameters; these numbers
are shown beside ours, never mixed into them.
"""

from __future__ import annotations

import json
import math
from importlib import resources

from ..calibration_target import EPISODE_NUMBER, Target, read_target, shipped_target

__all__ = [
    "ALGORITHMS",
    "LAKES",
    "ENVIRONMENTS",
    "ROW_LABELS",
    "TABLE_COLUMNS",
    "table_number",
    "load_reference",
    "reference_cell",
    "claims",
    "TARGET_KEYWORDS",
    "resolve_target",
    "is_shipped",
    "target_row",
]

#: The report's algorithms, lakes and environments, in its order.
ALGORITHMS = ("mc", "sarsa", "q_learning")
LAKES = ("4x4", "10x10")
ENVIRONMENTS = ("original", "reshaped", "valid")
#: Row names as the report's tables print them.
ROW_LABELS = {"original": "original", "reshaped": "reshape reward", "valid": "valid action"}
#: The report's four columns and the summary key each one is compared with. Its "episode
#: number" is read off training plots ("the number of falls stabilizes at about 1500 steps"),
#: the onset of a plateau of training behaviour: :func:`frozenlab.metrics.episodes_to_plateau`,
#: not the episode after which the greedy policy stays correct (``episodes_to_correct``).
#: Its ratio of falling is compared with our falling + cut where episodes are cut
#: (:mod:`frozenlab.report.table_data`).
TABLE_COLUMNS = {
    "ratio_reaching": "ratio of reaching",
    "ratio_falling": "ratio of falling",
    EPISODE_NUMBER: "episode number",
    "final_path_length": "episode length",
}
_JSON_COLUMNS = {"ratio_reaching": "ratio_reaching", "ratio_falling": "ratio_falling",
                 "episode_number": EPISODE_NUMBER, "episode_length": "final_path_length"}


def table_number(algorithm: str, lake: str) -> int | None:
    """The report's table number (mc 4x4 = 1 ... q_learning 10x10 = 6), None if not in it."""
    if algorithm not in ALGORITHMS or lake not in LAKES:
        return None
    return 1 + 2 * ALGORITHMS.index(algorithm) + LAKES.index(lake)


def load_reference() -> dict:
    """The parsed JSON: ``source``, ``columns``, ``notes``, ``tables``, ``claims`` (read anew on
    each call, a fraction of a millisecond; a caller that looks up many cells reads it once and
    passes it to :func:`reference_cell`)."""
    text = resources.files("frozenlab").joinpath("data/report_tables.json").read_text("utf-8")
    return json.loads(text)


def reference_cell(algorithm: str, lake: str, environment: str, *,
                   reference: dict | None = None) -> dict[str, float]:
    """The report's numbers for one row, keyed by the summary key each is compared with
    (``ratio_reaching``, ``ratio_falling``, ``episodes_to_plateau``, ``final_path_length``);
    NaN where the report says None (never) or has no such cell. ``reference``:
    :func:`load_reference`'s JSON, if already read."""
    ref = load_reference() if reference is None else reference
    row = ref["tables"].get(algorithm, {}).get(lake, {}).get(environment)
    out = {}
    for i, name in enumerate(ref["columns"]):
        value = None if row is None else row[i]
        out[_JSON_COLUMNS[name]] = math.nan if value is None else float(value)
    return out


def claims() -> list[str]:
    """The report's claims, in order (claim 1 is the first)."""
    return list(load_reference()["claims"])


#: The keywords ``frozenlab report --target`` reads (they win over a file of the same name).
TARGET_KEYWORDS = ("report", "none")


def resolve_target(target) -> Target | None:
    """What a report compares its tables with: ``"report"`` the report's Tables 1-6 (the
    shipped target), ``"none"`` or None nothing, a :class:`~frozenlab.calibration_target.Target`
    itself, any other string or path a target file (:func:`~frozenlab.calibration_target.
    read_target`, with its one-line ``TargetError``)."""
    if target is None or isinstance(target, Target):
        return target
    if isinstance(target, str) and target in TARGET_KEYWORDS:
        return shipped_target() if target == "report" else None
    return read_target(target)


def is_shipped(target: Target | None) -> bool:
    """Whether ``target`` is the report's own Tables 1-6 (whose claims and numbering apply)."""
    return target is not None and bool(target.source.get("shipped"))


def target_row(target: Target | None, algorithm: str, lake: str,
               environment: str) -> dict[str, float] | None:
    """The target's numbers for one row, keyed by the summary key each is compared with (as
    :func:`reference_cell`), NaN where it says never; None where it has no such row."""
    if target is None:
        return None
    row = target.tables.get(algorithm, {}).get(lake, {}).get(environment)
    if row is None:
        return None
    return {k: math.nan if v is None else float(v) for k, v in row.items()}
