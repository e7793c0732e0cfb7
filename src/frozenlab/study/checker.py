"""The type checker of study files: it collects every mistake, each under its key path
(``lakes[1].episodes: expected ...``), and :class:`StudyError` reports them all on one line.

Also here: the one ladder that names a TOML value's kind (:func:`kind`), and the checks of a
grid array's shape (one flat list of values of one kind, no value twice)."""

from __future__ import annotations

import json
import re

from ..validate import show

__all__ = ["StudyError", "Checker", "key_path", "kind", "kind_phrase",
           "grid_problems", "check_grid", "check_distinct_labels"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
#: The kinds of a grid array's values that may share an array (integers and floats are one
#: kind, numbers; for alpha and epsilon strings and tables are one kind, schedules).
_GRID_KIND = {"integer": "number", "number": "number", "boolean": "boolean", "string": "string",
              "table": "table"}
_SCHEDULE_KIND = {"string": "schedule", "table": "schedule"}
#: How an error line names a kind.
_PHRASE = {"boolean": "a boolean", "integer": "an integer", "number": "a number",
           "string": "a string", "list": "a list", "table": "a table"}


class StudyError(ValueError):
    """A study file with mistakes; ``errors`` lists each as ``"key.path: what is wrong"``."""

    def __init__(self, source: str, errors: list[str]):
        self.source = source
        self.errors = list(errors)
        n = len(self.errors)
        head = f"study {source}: " + (f"{n} errors: " if n > 1 else "")
        super().__init__(head + "; ".join(self.errors))


def key_path(path: str, key) -> str:
    """``path`` extended by a key (``lakes[1].map``; a key that is not bare is quoted) or an
    index (``seeds[2]``)."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    text = key if _BARE_KEY.match(str(key)) else json.dumps(str(key))
    return f"{path}.{text}" if path else text


#: The TOML kinds by Python type, in the order they are tried.
_KINDS = ((bool, "boolean"), (int, "integer"), (float, "number"), (str, "string"),
          (list, "list"), (dict, "table"))


def kind(value) -> str:
    """The kind of a TOML value: ``boolean``, ``integer``, ``number`` (a float), ``string``,
    ``list`` or ``table``; another Python type by its name (a TOML date is ``date``)."""
    for kind_type, name in _KINDS:  # bool before int: True is an int too
        if isinstance(value, kind_type):
            return name
    return type(value).__name__


def kind_phrase(value) -> str:
    """:func:`kind` as an error line says it: ``an integer``, ``a table``, ..."""
    k = kind(value)
    return _PHRASE.get(k, k)


class Checker:
    """Collects every mistake, each under its key path, once."""

    def __init__(self):
        self.errors: list[str] = []
        self._seen: set[str] = set()

    def add(self, path: str, message: str) -> None:
        text = f"{path}: {message}" if path else message
        if text not in self._seen:
            self._seen.add(text)
            self.errors.append(text)

    def unknown(self, path: str, table: dict, allowed) -> None:
        for key in table:
            if key not in allowed:
                self.add(key_path(path, key), f"unknown key, expected one of {', '.join(allowed)}")

    def table(self, path: str, value) -> dict | None:
        if isinstance(value, dict):
            return value
        self.add(path, f"expected a table, got {kind_phrase(value)} {show(value)}")
        return None

    def integer(self, path: str, value, low: int, high: int) -> int | None:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            self.add(path, f"expected an integer from {low} to {high}, got {show(value)}")
            return None
        return value

    def string(self, path: str, value) -> str | None:
        if not isinstance(value, str) or not value.strip():
            self.add(path, f"expected a non-empty string, got {kind_phrase(value)} {show(value)}")
            return None
        return value

    def seeds(self, path: str, value, most: int) -> tuple[int, ...]:
        """A count N from 1 to ``most`` (seeds 0..N-1) or a list of distinct integers >= 0."""
        if isinstance(value, list):
            if not value:
                self.add(path, "expected at least one seed, got an empty list")
                return ()
            if len(value) > most:
                self.add(path, f"expected at most {most} seeds, got {len(value)}")
                return ()
            out: dict[int, None] = {}
            for i, s in enumerate(value):
                if self.integer(key_path(path, i), s, 0, 2**63 - 1) is not None:
                    if s in out:
                        self.add(key_path(path, i), f"seed {s} given twice")
                    out[s] = None
            return tuple(out)
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= most:
            self.add(path, f"expected a count N from 1 to {most} (seeds 0..N-1) or a list of "
                     f"integers >= 0, got {show(value)}")
            return ()
        return tuple(range(value))


def grid_problems(path: str, values: list, schedules: bool = False) -> list[tuple[str, str]]:
    """What is wrong with the shape of a grid array (not with its values): empty, an array
    inside, values of more than one kind (``schedules``: alpha or epsilon, whose strings and
    tables are one kind). Each as (key path, message)."""
    if not values:
        return [(path, "expected at least one value, got an empty list")]
    nested = [(key_path(path, j), f"expected one value, got a list {show(v)}; a grid is one flat "
               "list of values") for j, v in enumerate(values) if isinstance(v, list)]
    if nested:
        return nested
    kinds = list(dict.fromkeys(_GRID_KIND[k] for v in values if (k := kind(v)) in _GRID_KIND))
    groups = {_SCHEDULE_KIND.get(k, k) if schedules else k for k in kinds}
    if len(groups) > 1:
        named = " and ".join(f"{k}s" for k in kinds)
        hint = (" (write every schedule as a string or a table: \"0.1\", \"visit_count\", "
                "{ kind = ... })" if schedules else "")
        return [(path, f"expected values of one kind, got {named} {show(values)}{hint}")]
    return []


def check_grid(path: str, values: list, chk: Checker, schedules: bool = False) -> bool:
    """:func:`grid_problems`, reported; True if there is none."""
    problems = grid_problems(path, values, schedules)
    for p, message in problems:
        chk.add(p, message)
    return not problems


def check_distinct_labels(path: str, labels: list[str], chk: Checker) -> bool:
    """No label twice in a grid array (it would be one run twice); True if none is."""
    seen: dict[str, int] = {}
    ok = True
    for j, label in enumerate(labels):
        if label in seen:
            chk.add(key_path(path, j), f"value {label} given twice (also at [{seen[label]}]); "
                    "each value of a grid must differ")
            ok = False
        else:
            seen[label] = j
    return ok
