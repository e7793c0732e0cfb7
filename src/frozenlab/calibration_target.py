"""A calibration target: the table rows :mod:`frozenlab.calibrate` chooses settings against
(by default the report's Tables 1-6), read and validated.

A JSON object with the schema of the shipped ``frozenlab/data/report_tables.json`` (the file
:func:`frozenlab.report.reference.load_reference` reads)::

    {"tables": {ALGORITHM: {LAKE: {ENVIRONMENT:
        [ratio_reaching, ratio_falling, episode_number, episode_length]}}}}

``ratio_reaching`` and ``ratio_falling`` are shares in [0, 1]; ``episode_number`` (read as
:func:`frozenlab.metrics.episodes_to_plateau`, the report's own reading of its plots: the
onset of the plateau of reaching, >= 1) and ``episode_length`` (moves of the final greedy
path, >= 0) are numbers or ``null``, meaning never (no correct policy, no path). Other
top-level keys (``source``, ``columns``, ``notes``, ``claims``) are optional; ``columns``, if
given, must be those four names in that order. Algorithm names may be aliases
(``q-learning``). Every algorithm and lake of a target file must be in the study; the shipped
tables are used for the (lake, algorithm) pairs
the study has (at least one), and the others are listed as skipped.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, NoReturn

from .algorithms import canonical

__all__ = ["COLUMNS", "EPISODE_NUMBER", "TARGET_COLUMNS", "SHIPPED", "TargetError", "Row", "Target",
           "parse_target", "shipped_target", "read_target"]

#: The four numbers of a row, as the summary keys they are compared with, in the target's
#: column order (the report's falling is compared with our falling + cut, see
#: :mod:`frozenlab.calibrate`).
COLUMNS = ("ratio_reaching", "ratio_falling", "episodes_to_plateau", "final_path_length")
#: The summary key the report's "episode number" is compared with: the onset of the plateau
#: of reaching (:func:`frozenlab.metrics.episodes_to_plateau`).
EPISODE_NUMBER = COLUMNS[2]
#: The same four as the target file names them (``columns`` of report_tables.json).
TARGET_COLUMNS = ("ratio_reaching", "ratio_falling", "episode_number", "episode_length")

SHIPPED = "frozenlab/data/report_tables.json"


class TargetError(ValueError):
    """A target that cannot be used: one line naming the file, the key path and the problem."""


Row = dict[str, float | None]  # summary key -> target number (None: never)


@dataclass
class Target:
    """A validated target: ``tables[algorithm][lake][environment]`` = a :data:`Row`, the
    algorithm names canonical; ``source`` describes it; ``strict``: every algorithm and lake
    must be in the study (a target file), else pairs the study lacks are skipped."""

    tables: dict[str, dict[str, dict[str, Row]]]
    source: dict[str, Any]
    strict: bool = True
    where: str = "target"




def _number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _check_row(value, path: str, fail: Callable[[str], NoReturn]) -> Row:
    if not isinstance(value, list) or len(value) != 4:
        fail(f"{path}: expected a list of 4 entries [ratio_reaching, ratio_falling, "
             f"episode_number, episode_length], got {_show(value)}")
    row: Row = {}
    for i, (key, name) in enumerate(zip(COLUMNS, TARGET_COLUMNS, strict=True)):
        v = value[i]
        here = f"{path}[{i}] ({name})"
        if i < 2:
            if not _number(v) or not 0 <= v <= 1:
                fail(f"{here}: expected a share from 0 to 1, got {_show(v)}")
        elif v is not None:
            low = 1 if i == 2 else 0
            if not _number(v) or v < low:
                fail(f"{here}: expected a number >= {low} or null (never), got {_show(v)}")
        row[key] = None if v is None else float(v)
    return row


def _show(value) -> str:
    text = json.dumps(value)
    return text if len(text) <= 60 else text[:57] + "..."


def parse_target(data, where: str = "target", *, strict: bool = True,
                 source: dict[str, Any] | None = None) -> Target:
    """Validate a parsed target (see the module docstring); raise :class:`TargetError` naming
    ``where`` and the key path of the first problem."""

    def fail(message: str) -> NoReturn:
        raise TargetError(f"{where}: {message}")

    if not isinstance(data, dict):
        fail(f"expected a JSON object with a 'tables' key, got {_show(data)}")
    if "columns" in data and data["columns"] != list(TARGET_COLUMNS):
        fail(f"columns: expected {json.dumps(list(TARGET_COLUMNS))}, got {_show(data['columns'])}")
    if "tables" not in data:
        fail("tables: missing (expected tables[algorithm][lake][environment] = [ratio_reaching, "
             "ratio_falling, episode_number, episode_length])")
    tables = data["tables"]
    if not isinstance(tables, dict) or not tables:
        fail(f"tables: expected an object of algorithms, got {_show(tables)}")
    out: dict[str, dict[str, dict[str, Row]]] = {}
    for alg, lakes in tables.items():
        try:
            name = canonical(alg)
        except ValueError:
            fail(f"tables.{alg}: unknown algorithm {alg!r}")
        if name in out:
            fail(f"tables.{alg}: algorithm {name!r} given twice")
        if not isinstance(lakes, dict) or not lakes:
            fail(f"tables.{alg}: expected an object of lakes, got {_show(lakes)}")
        out[name] = {}
        for lake, envs in lakes.items():
            if not isinstance(envs, dict) or not envs:
                fail(f"tables.{alg}.{lake}: expected an object of environments, got {_show(envs)}")
            out[name][lake] = {env: _check_row(row, f"tables.{alg}.{lake}.{env}", fail)
                               for env, row in envs.items()}
    if source is None:
        source = {"file": where, "source": data.get("source")}
    return Target(out, source, strict, where)


def shipped_target() -> Target:
    """The report's Tables 1-6 (the shipped ``frozenlab/data/report_tables.json``, the file
    ``frozenlab.report.reference.load_reference()`` reads)."""
    text = resources.files("frozenlab").joinpath("data/report_tables.json").read_text("utf-8")
    data = json.loads(text)
    return parse_target(data, SHIPPED, strict=False,
                        source={"file": None, "shipped": SHIPPED, "source": data.get("source")})


def read_target(path) -> Target:
    """A target file, validated; :class:`TargetError` (one line) if it is missing, unreadable,
    not JSON or of the wrong schema."""
    path = Path(path)
    where = f"target file {str(path)!r}"
    try:
        text = path.read_text("utf-8")
    except FileNotFoundError:
        raise TargetError(f"{where} does not exist") from None
    except IsADirectoryError:
        raise TargetError(f"{where} is a directory") from None
    except UnicodeDecodeError:
        raise TargetError(f"{where}: not UTF-8 text") from None
    except OSError as exc:
        raise TargetError(f"{where}: unreadable ({exc.strerror or exc.__class__.__name__})") \
            from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise TargetError(f"{where}: not valid JSON ({exc.msg} at line {exc.lineno} column "
                          f"{exc.colno})") from None
    return parse_target(data, where, strict=True,
                        source={"file": str(path), "source": data.get("source")
                                if isinstance(data, dict) else None})
