"""The calibration's summary as the tables read it: ``frozenlab/data/calibration.json``, written
by ``frozenlab calibrate --write-study`` for the built-in ``report`` study (format 1).

The tables use two of its parts: ``not_comparable``, the (lake, algorithm) pairs of which no
setting of the grid honours the report's protocol (their cells are marked not comparable and
count as not matched), and ``headline``, the same count as the tables' headline for grid
settings drawn at random (``baseline``: median and range) and for the best one setting per
(lake, algorithm) (``ceiling``), with the target numbers no setting reaches (``unreachable``).
The file belongs to one study, so nothing reads it behind the caller's back:
:func:`load_calibration` reads it and the caller hands it to
:func:`frozenlab.report.table_data.build_tables` for that study only. Every other part of the
file (``cap``, ...) is the calibration's own and is not checked here; ``choices``, if given, must
be a list (the report's fitting section, :mod:`frozenlab.report.fitting`, reads it).
"""

from __future__ import annotations

import json
import math
from importlib import resources

from ..calibration_data import FORMAT

__all__ = ["CALIBRATION_FORMAT", "load_calibration", "check_calibration", "not_comparable",
           "table_part", "kept_calibration"]

#: The format of ``calibration.json`` this module reads (the writer's,
#: :data:`frozenlab.calibration_data.FORMAT`).
CALIBRATION_FORMAT = FORMAT


def load_calibration() -> dict | None:
    """The shipped ``frozenlab/data/calibration.json``, checked (:func:`check_calibration`), or
    None when the package has none."""
    path = resources.files("frozenlab").joinpath("data/calibration.json")
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text("utf-8"))
    except ValueError as exc:
        raise ValueError(f"calibration.json: not valid JSON ({exc})") from None
    return check_calibration(data)


def _fail(where: str, expected: str, value) -> ValueError:
    return ValueError(f"{where}: expected {expected}, got {value!r}")


def _number(where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(where, "a finite number", value)
    return float(value)


def _count(where: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise _fail(where, "a whole number >= 0", value)
    return value


def _names(where: str, entry, keys: tuple[str, ...]) -> None:
    if not isinstance(entry, dict):
        raise _fail(where, f"an object with {', '.join(keys)}", entry)
    for key in keys:
        if not isinstance(entry.get(key), str) or not entry[key]:
            raise _fail(f"{where}.{key}", "a non-empty string", entry.get(key))


def _entries(where: str, value, keys: tuple[str, ...]) -> None:
    if not isinstance(value, list):
        raise _fail(where, "a list", value)
    for i, entry in enumerate(value):
        _names(f"{where}[{i}]", entry, keys)


def check_calibration(calibration) -> dict:
    """``calibration`` itself when the parts the tables read are well formed, else a
    ``ValueError`` naming the first bad field: ``format`` 1; ``headline`` (optional):
    ``informative`` and ``ceiling`` whole numbers, ``baseline`` with numbers ``median``,
    ``low``, ``high`` and a whole number ``draws``, ``unreachable`` a list of ``{lake,
    algorithm, environment, metric}``; ``not_comparable`` (optional): a list of ``{lake,
    algorithm, why}``."""
    if not isinstance(calibration, dict):
        raise _fail("calibration", "a dict (calibration.json)", type(calibration).__name__)
    if calibration.get("format") != CALIBRATION_FORMAT:
        raise _fail("calibration.format", str(CALIBRATION_FORMAT), calibration.get("format"))
    head = calibration.get("headline")
    if head is not None:
        if not isinstance(head, dict):
            raise _fail("calibration.headline", "an object", head)
        _count("calibration.headline.informative", head.get("informative"))
        _count("calibration.headline.ceiling", head.get("ceiling"))
        base = head.get("baseline")
        if not isinstance(base, dict):
            raise _fail("calibration.headline.baseline", "an object with median, low, high, "
                        "draws", base)
        for key in ("median", "low", "high"):
            _number(f"calibration.headline.baseline.{key}", base.get(key))
        _count("calibration.headline.baseline.draws", base.get("draws"))
        _entries("calibration.headline.unreachable", head.get("unreachable", []),
                 ("lake", "algorithm", "environment", "metric"))
    if "not_comparable" in calibration:
        _entries("calibration.not_comparable", calibration["not_comparable"],
                 ("lake", "algorithm", "why"))
    if "choices" in calibration and not isinstance(calibration["choices"], list):
        raise _fail("calibration.choices", "a list", calibration["choices"])
    return calibration


def not_comparable(calibration: dict | None) -> dict[tuple[str, str], str]:
    """``{(lake, algorithm): why}`` of the calibration's ``not_comparable`` pairs (empty for
    None)."""
    if calibration is None:
        return {}
    check_calibration(calibration)
    return {(e["lake"], e["algorithm"]): e["why"]
            for e in calibration.get("not_comparable", [])}


#: The parts of a calibration the tables and their reading use.
TABLE_PARTS = ("format", "study", "headline", "not_comparable")


def table_part(calibration: dict) -> dict:
    """What the tables keep of ``calibration`` (in their frame's ``attrs``, which pandas
    deep-copies on every operation, so never the whole file): :data:`TABLE_PARTS`, and of each
    choice its lake, algorithm, setting and cells."""
    part = {k: calibration[k] for k in TABLE_PARTS if k in calibration}
    if "choices" in calibration:
        part["choices"] = [{k: c.get(k) for k in ("lake", "algorithm", "setting", "cells")}
                           for c in calibration["choices"]]
    return part


class _Kept:
    """A calibration kept with a table (``attrs["calibration"]``) by reference: pandas
    deep-copies ``attrs`` on every operation, and the tables only read it."""

    __slots__ = ("data",)

    def __init__(self, data: dict):
        self.data = data

    def __deepcopy__(self, memo) -> _Kept:
        return self


def keep(calibration: dict) -> _Kept:
    """What :func:`frozenlab.report.table_data.build_tables` puts in its frame's ``attrs``."""
    return _Kept(table_part(calibration))


def kept_calibration(tables) -> dict | None:
    """The calibration :func:`keep` kept with ``tables`` (a DataFrame), or None."""
    kept = tables.attrs.get("calibration")
    return kept.data if isinstance(kept, _Kept) else None
