"""Study files: TOML in, a validated grid of fully resolved runs out.

A study is lakes × environments × algorithms × settings × seeds. Every run is one call of
:func:`frozenlab.train` with keyword arguments resolved here, so a run is a pure function of its
resolved config, and its id is a short hash of that config's canonical JSON.

Schema
======

Top level (``name``, ``description`` and ``traces`` optional; ``seeds``, ``algorithms`` and
``lakes`` required)::

    name        = "report"          # default: the file's stem
    description = "..."             # free text, kept in study.json
    seeds       = 20                # N ≥ 1 → seeds 0..N-1, or a list of distinct integers ≥ 0
    algorithms  = ["mc", "sarsa", "q_learning"]   # or one name; aliases such as "q-learning" ok
    episodes    = 5000              # default for every lake (optional; an array is a grid axis)
    max_steps   = 100               # default for every lake (optional; else train()'s default,
                                    # max(100, 2 · states); an array is a grid axis); "none":
                                    # no step limit (the report's protocol, see below)
    step_cap    = 100000            # with max_steps = "none": the safety cap (default 10⁵)
    traces      = "binned"          # what the store keeps of each run's per-episode trace:
                                    # "binned" learning curves (default) or the "full" trace

``traces`` is a storage option of the study, not part of any run: it is in
:attr:`Study.traces` and ``study.json`` but in no run config, so it changes no run id and no
fingerprint.

``lakes`` is a list. An item is either a map string (a built-in name such as ``"4x4"`` or a map
file, relative to the study file) or a table::

    [[lakes]]
    map       = "4x4"               # built-in name, file path, a list of rows ["SFFF", ...], or
                                    # random lakes (below)
    name      = "small"             # label of the lake in the results; default: the map string
                                    # (a file's stem), or "lake<i>" for rows
    episodes  = 3000                # required unless given at the top level; array: grid axis
    max_steps = 100                 # array: grid axis; "none": no step limit
    step_cap  = 100000              # with max_steps = "none" (default: the top level's, or 10⁵)
    hyperparameters = { default = { gamma = 0.9 }, mc = { alpha = 0.1 } }   # this lake only

``environments`` maps a name to a variant of the lake (default: ``original = {}``)::

    [environments]
    original = { rewards = "original", actions = "all" }   # the defaults: original, all, slip 0
    reshaped = { rewards = "reshaped" }                    # or rewards = [goal, hole, step]
    valid    = { actions = "valid" }
    slippery = { slip = [0.1, 0.2] }                       # a list expands to a grid

A list of values for ``rewards``, ``actions`` or ``slip`` (for ``rewards`` a list of schemes, e.g.
``["original", [10, -1, -0.01]]``; a list of three numbers is one scheme) makes one environment
per combination, named ``name[key=value,...]`` (e.g. ``slippery[slip=0.1]``).

**No step limit** (the report's protocol: "an episode ends when the robot reaches the frisbee or
falls into a hole"): ``max_steps = "none"``, at the top level, in a ``[[lakes]]`` item or as a
value of a ``max_steps`` array (``max_steps = [200, "none"]``; its setting label is ``none``,
as in ``max_steps=none``). Such a run's config holds ``"max_steps": null`` and ``"step_cap"``,
the moves after which :func:`frozenlab.train` cuts an episode that has not ended (a policy
bumping into a wall; ``step_cap``, an integer from 1 to :data:`MAX_STEPS`, default
:data:`frozenlab.model.DEFAULT_STEP_CAP`, 10⁵). Cut episodes are counted in the summary
(``episodes_cut``, ``ratio_cut``). A run with a step limit has no ``step_cap`` key, so its
config and id are those it had before the key existed; ``step_cap`` is refused where no
``max_steps`` is ``"none"``.

``hyperparameters`` holds tables, lowest precedence first: :func:`frozenlab.train`'s defaults
(:func:`frozenlab.defaults.default_hyperparameters`), ``[hyperparameters.default]``,
``[hyperparameters.<algorithm>]``, ``[hyperparameters.<lake>.default]`` and
``[hyperparameters.<lake>.<algorithm>]`` (a ``hyperparameters`` table inside a ``[[lakes]]``
item is the same as ``[hyperparameters.<lake>]``; a key given in both is an error). Keys::

    gamma       = 0.95              # discount in [0, 1]
    alpha       = 0.1               # step size in (0, 1] or a schedule; "visit_count" → 1/n(s, a)
    epsilon     = 0.1               # exploration rate in [0, 1] or a schedule
    q_init      = 0.0               # initial Q of non-terminal states
    check_every = 10                # stochastic lakes: exact greedy check every this many episodes
    first_visit = true              # Monte Carlo only
    learn_truncated = true          # Monte Carlo only
    episodes    = 100000            # training length, in place of the lake's (e.g. a longer one
                                    # for Monte Carlo); an array is a grid axis

A schedule is a number, a string (``"linear:1:0.01:5000"``, ``"visit_count"``) or a table
``{ kind = "constant" | "linear" | "exponential" | "visit_count", ... }`` as
:meth:`frozenlab.schedules.Schedule.coerce` reads it. In a linear schedule ``episodes`` may also
be a share of the lake's episodes, ``"50%"``, so one table serves lakes of different lengths.

Grids
=====

A TOML array in place of a hyperparameter's value makes that hyperparameter a grid axis, and
the axes multiply. Every key above may be an array, at every layer, and so may ``episodes`` and
``max_steps`` (top level or in a ``[[lakes]]`` item); precedence is as for single values: a
higher layer's value, array or not, replaces a lower layer's for that key::

    [hyperparameters.default]
    gamma   = [0.9, 0.99]                                   # 2 values
    epsilon = [{ kind = "constant", start = 0.1 },          # 2 schedules
               { kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }]
    [hyperparameters.mc]
    alpha   = ["visit_count", "linear:0.5:0.05:3000"]       # mc: 2 × 2 × 2 = 8 settings
    [hyperparameters.sarsa]
    gamma   = 0.99                                          # sarsa: no gamma axis, 2 settings

An array holds at least one value, all of one kind (all numbers, all booleans, all strings or
all tables; for ``alpha`` and ``epsilon`` strings and tables are one kind, schedules, so
``["visit_count", { kind = "linear", ... }]`` is fine but ``[0.1, "visit_count"]`` is not:
write ``"0.1"``), no array inside it, and no value twice: two values with the same setting
label, or two schedules that resolve to the same schedule on a lake, are refused (they would be
one run twice). Each value is checked as a single value would be, at the path ``<key>[i]``. A
one-value array is an axis of one value (it appears in the setting id).

**Settings.** Each grid point of a (lake, algorithm) is a *setting*, and every cell and run
carries its id under the key ``"setting"``. The id joins ``key=value`` for each axis of that
(lake, algorithm) with ``,``, in the fixed key order of :data:`AXES`: ``episodes``,
``max_steps``, ``epsilon``, ``alpha``, ``gamma``, ``q_init``, ``check_every``, ``first_visit``,
``learn_truncated``; with no axis it is ``"default"``. For example
``epsilon=linear:1:0.01:50%,alpha=0.1,gamma=0.99``. Each value is formatted from what the file
wrote, by :func:`setting_label`, with no dependence on the process, machine or locale:

- a number in its shortest round-trip form (Python's ``repr``), an integral value without a
  fraction (``1.0`` → ``1``, ``0.01`` → ``0.01``, ``1e-05`` → ``1e-05``); booleans ``true`` and
  ``false``;
- a string as written (surrounding space stripped): ``"linear:1:0.01:5000"``, ``"visit_count"``;
- a schedule table as ``kind:field:...`` with the fields in the order of the string form
  (constant: start; linear: start, end, episodes; exponential: start, decay, floor;
  visit_count: power), an omitted field as its default (floor 0, power 1) and a share such as
  ``"50%"`` as written (space removed): ``{ kind = "linear", start = 1.0, end = 0.01,
  episodes = "50%" }`` → ``linear:1:0.01:50%``.

Settings are in grid order: the product of the axes in the key order above, the last varying
fastest, each axis's values in the order written. Cells are ordered lake, environment,
algorithm, setting; :attr:`Study.runs` is cells × seeds, seeds innermost, and runs stay
paired: seed k is seed k in every setting. :attr:`Study.settings` lists, per (lake, algorithm),
the axes and each setting's id, values as written and labels.

**Run ids ignore the setting id.** :func:`run_id` hashes a config without its ``"setting"`` key
and :func:`train_kwargs` drops it, so labelling (adding an axis later relabels existing
settings) never changes a run's id: a run written as ``gamma = 0.9`` and as one point of
``gamma = [0.9, 0.99]`` is the same run, with the same id. :attr:`Study.fingerprint` also hashes
the cells without it.

A grid may give at most :data:`MAX_RUNS` (10⁶) runs in all (cells × seeds); the count is the
product of the axis lengths, computed before any cell is built, and a larger grid is refused
with one line naming the count and the limit.

Random lakes
============

A ``[[lakes]]`` item whose ``map`` is a table asks for random lakes,
:meth:`frozenlab.maps.LakeMap.random` ``(size, hole_fraction=holes, seed=s)``, each with a
guaranteed path from S to G, one lake per seed::

    [[lakes]]
    map = { random = "10x10", holes = 0.25, seeds = 20 }   # 20 lakes, seeds 0..19
    name = "r10"                     # default "random<rows>x<cols>", e.g. "random10x10"
    episodes = 20000

- ``random``: the size, ``"<rows>x<cols>"`` (``"10x10"``, ``"8x12"``) or an integer N (N × N),
  each side from 2 to 1000;
- ``holes``: the share of cells that are holes, in [0, 1) (default 0.25);
- ``seeds``: N from 1 to 10000 (seeds 0..N-1) or a list of distinct integers ≥ 0 (required).

The lakes are named ``<name>-<seed>`` (``random10x10-0``, ``random10x10-1``, ...), in the order
of the seeds. The item's ``episodes``, ``max_steps`` and ``hyperparameters`` apply to every one
of them, and so does ``[hyperparameters.<name>]`` with the base name;
``[hyperparameters.<name>-<seed>]`` applies to one of them (a key given in two of these tables is
an error). A lake's seed only draws its map: runs on every lake use the study's seeds.

Seeds
=====

A run's seed is the study's seed itself: run ``(lake, environment, algorithm, setting, seed)``
calls ``train(..., seed=seed)``, which seeds its generator with ``numpy.random.SeedSequence(seed)``.
Runs of one seed in different cells therefore share their random stream (common random numbers:
the comparison between environments, algorithms and settings is paired, which lowers its
variance), and a stored run can be recomputed by calling :func:`frozenlab.train` with its stored
kwargs.

Validation
==========

:func:`read_study` checks the whole file before anything runs and collects every mistake with
its key path (``lakes[1].episodes: expected an integer from 1 to 100000000, got -5``,
``hyperparameters.sarsa.alpha[2]: value = 1.5 is outside (0, 1]``); hyperparameters are checked
with the checks :func:`frozenlab.train` itself uses (``Schedule.coerce(...).validate(...)``, the
same γ and integer checks), for every (lake, algorithm) they resolve to. If anything is wrong it
raises one :class:`StudyError` listing them all; the command line prints them on one line,
separated by ``; ``. No cell is built while there is a mistake.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..algorithms import ALGORITHMS, ALIASES, canonical
from ..defaults import default_hyperparameters
from ..maps import BUILTIN_NAMES, LakeMap, MapError
from ..model import (
    ACTION_SETS,
    DEFAULT_STEP_CAP,
    TabularModel,
    default_max_steps,
    resolve_rewards,
)
from ..schedules import Schedule
from ..validate import check_int, check_unit

__all__ = ["Study", "StudyError", "read_study", "parse_study", "run_id", "train_kwargs",
           "canonical_json", "setting_label", "HYPERPARAMETERS", "AXES", "TRACES", "MAX_RUNS",
           "MAX_EPISODES", "MAX_STEPS"]

MAX_EPISODES = 100_000_000
MAX_STEPS = 10_000_000
#: The most runs (cells × seeds) a study may have.
MAX_RUNS = 1_000_000
#: What the store keeps of a run's per-episode trace; the first is the default.
TRACES = ("binned", "full")
STUDY_FORMAT = "frozenlab.study/2"  # the format of a study directory's study.json
TOP_KEYS = ("name", "description", "seeds", "algorithms", "episodes", "max_steps", "step_cap",
            "traces", "lakes", "environments", "hyperparameters")
LAKE_KEYS = ("map", "name", "episodes", "max_steps", "step_cap", "hyperparameters")
#: ``max_steps = "none"``: no step limit (the report's protocol), its setting label.
NO_LIMIT = "none"
RANDOM_KEYS = ("random", "holes", "seeds")
MAX_RANDOM_LAKES = 10_000
MAX_RANDOM_SIDE = 1000
ENV_KEYS = ("rewards", "actions", "slip")
HYPERPARAMETERS = ("gamma", "alpha", "epsilon", "q_init", "check_every", "first_visit",
                   "learn_truncated")
#: The keys of a hyperparameter table: the hyperparameters and ``episodes`` (a training length
#: of one algorithm, or of one (lake, algorithm), in place of the lake's).
TABLE_KEYS = (*HYPERPARAMETERS, "episodes")
#: The grid axes in the order of a setting id.
AXES = ("episodes", "max_steps", "epsilon", "alpha", "gamma", "q_init", "check_every",
        "first_visit", "learn_truncated")
MC_ONLY = ("first_visit", "learn_truncated")
SETTING = "setting"
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_PERCENT = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*%\s*$")
_SIZE = re.compile(r"^\s*(\d+)\s*x\s*(\d+)\s*$")
_SCHEDULE_FIELDS = {"constant": ("start",), "linear": ("start", "end", "episodes"),
                    "exponential": ("start", "decay", "floor"), "visit_count": ("power",)}
_FIELD_DEFAULTS = {"floor": 0.0, "power": 1.0}


class StudyError(ValueError):
    """A study file with mistakes; ``errors`` lists each as ``"key.path: what is wrong"``."""

    def __init__(self, source: str, errors: list[str]):
        self.source = source
        self.errors = list(errors)
        n = len(self.errors)
        head = f"study {source}: " + (f"{n} errors: " if n > 1 else "")
        super().__init__(head + "; ".join(self.errors))


def canonical_json(value) -> str:
    """The one JSON text of ``value`` that ids and fingerprints hash: sorted keys, no spaces."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False)


def _digest(value, n: int = 16) -> str:
    return hashlib.sha256(canonical_json(value).encode()).hexdigest()[:n]


def _without_setting(config: dict) -> dict:
    return {k: v for k, v in config.items() if k != SETTING} if SETTING in config else config


def run_id(config: dict) -> str:
    """The run's id: the first 16 hex digits of the SHA-256 of its config's canonical JSON,
    without the config's ``"setting"`` key (a label, not an input of the run)."""
    return _digest(_without_setting(config))


def train_kwargs(config: dict) -> dict:
    """``frozenlab.train`` keyword arguments of a resolved run config (``env`` is the lake;
    the labels ``lake``, ``environment`` and ``setting`` are dropped)."""
    kw = {k: v for k, v in config.items() if k not in ("lake", "environment", "map", SETTING)}
    kw["env"] = LakeMap.parse(config["map"])
    if isinstance(kw["rewards"], list):
        kw["rewards"] = tuple(kw["rewards"])
    kw["alpha"] = dict(kw["alpha"])
    kw["epsilon"] = dict(kw["epsilon"])
    return kw


def _number_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    x = float(value)
    if x.is_integer() and abs(x) < 1e16:
        return str(int(x))
    return repr(x)  # the shortest text that reads back to x; no locale involved


def setting_label(value) -> str:
    """The text of one grid value in a setting id, formatted from what the file wrote (see the
    module docstring): ``0.5`` → ``0.5``, ``1.0`` → ``1``, ``True`` → ``true``, a string as
    written, ``{"kind": "linear", "start": 1.0, "end": 0.01, "episodes": "50%"}`` →
    ``linear:1:0.01:50%``."""
    if isinstance(value, bool | int | float):
        return _number_text(value)
    if isinstance(value, str):
        return value.strip()
    if isinstance(value, dict):
        kind = str(value.get("kind", "constant")).strip().replace("-", "_")
        parts = [kind]
        for name in _SCHEDULE_FIELDS.get(kind, ()):
            if kind == "constant":
                v = value.get("value", value.get("start"))
            else:
                v = value.get(name, _FIELD_DEFAULTS.get(name))
            parts.append(re.sub(r"\s+", "", v) if isinstance(v, str) else
                         "" if v is None else _number_text(v))
        return ":".join(parts)
    return str(value)


def _setting_id(labels: dict[str, str]) -> str:
    return ",".join(f"{k}={v}" for k, v in labels.items()) or "default"


# --------------------------------------------------------------------------- the resolved study
@dataclass(frozen=True)
class Study:
    """A validated study: its lakes, environments, algorithms, seeds and one config per cell
    (lake × environment × algorithm × setting); :attr:`runs` adds the seeds.

    ``settings`` has one entry per (lake, algorithm), in the order lake, algorithm::

        {"lake": "4x4", "algorithm": "sarsa", "axes": ["alpha", "gamma"],
         "settings": [{"setting": "alpha=0.1,gamma=0.9", "values": {"alpha": 0.1, "gamma": 0.9},
                       "labels": {"alpha": "0.1", "gamma": "0.9"}}, ...]}

    (``values`` as the file wrote them, e.g. a schedule table with ``"50%"``; the resolved
    values are in the cells). With no axis the one setting is ``"default"`` with empty values.
    ``traces`` is ``"binned"`` or ``"full"``, a storage option that is in no run config."""

    name: str
    description: str
    seeds: tuple[int, ...]
    algorithms: tuple[str, ...]
    lakes: tuple[dict, ...]          # {"name", "map" (rows), "source", "episodes", "max_steps"
                                     # (a list if an axis; "none": no step limit), "step_cap"
                                     # (only with a "none"), "random" (random lakes only)}
    environments: tuple[dict, ...]   # {"name", "rewards", "actions", "slip"}
    cells: tuple[dict, ...]          # run configs without "seed", in grid order
    settings: tuple[dict, ...] = ()  # per (lake, algorithm): its axes and settings
    traces: str = TRACES[0]
    source_text: str = field(default="", repr=False, compare=False)
    source_path: str | None = field(default=None, compare=False)

    @property
    def fingerprint(self) -> str:
        """Hash of everything but the seeds (and the setting labels and ``traces``): a results
        directory accepts a rerun with other seeds of the same study (it grows), and refuses
        any other study."""
        return _digest({"name": self.name, "cells": [_without_setting(c) for c in self.cells]})

    @property
    def runs(self) -> list[dict]:
        """Every run's resolved config (``cells`` × ``seeds``), seeds innermost."""
        return [{**cell, "seed": seed} for cell in self.cells for seed in self.seeds]

    def settings_of(self, lake: str, algorithm: str) -> list[dict]:
        """The settings of (``lake``, ``algorithm``) in grid order (see the class docstring)."""
        algorithm = canonical(algorithm)
        for entry in self.settings:
            if entry["lake"] == lake and entry["algorithm"] == algorithm:
                return list(entry["settings"])
        raise KeyError(f"no lake {lake!r} with algorithm {algorithm!r} in study {self.name!r}")

    def with_seeds(self, seeds) -> Study:
        seeds = tuple(sorted(set(int(s) for s in seeds)))
        return dataclasses.replace(self, seeds=seeds)

    def to_dict(self) -> dict:
        """The resolved study as stored in ``study.json`` (plus its fingerprint and run ids)."""
        runs = self.runs
        return {"format": "frozenlab.study/1", "name": self.name,
                "description": self.description, "fingerprint": self.fingerprint,
                "traces": self.traces,
                "seeds": list(self.seeds), "algorithms": list(self.algorithms),
                "lakes": [dict(x) for x in self.lakes],
                "environments": [dict(x) for x in self.environments],
                "cells": [dict(c) for c in self.cells],
                "settings": [dict(s) for s in self.settings],
                "runs": [{"run_id": run_id(r), **r} for r in runs]}

    @classmethod
    def from_dict(cls, data: dict) -> Study:
        """The study of a ``study.json``; one written before settings existed gets the setting
        ``"default"`` in every cell (it had no grid axes)."""
        cells = tuple(c if SETTING in c else {**c, SETTING: "default"} for c in data["cells"])
        settings = data.get("settings")
        if settings is None:
            settings = _settings_from_cells(cells)
        return cls(data["name"], data.get("description", ""), tuple(data["seeds"]),
                   tuple(data["algorithms"]), tuple(data["lakes"]), tuple(data["environments"]),
                   cells, tuple(settings), data.get("traces", TRACES[0]))


def _settings_from_cells(cells) -> list[dict]:
    """Settings (ids only) recovered from cells, for a ``study.json`` that does not list them."""
    out: dict[tuple[str, str], dict] = {}
    for c in cells:
        entry = out.setdefault((c["lake"], c["algorithm"]), {
            "lake": c["lake"], "algorithm": c["algorithm"], "axes": [], "settings": []})
        if all(s["setting"] != c[SETTING] for s in entry["settings"]):
            entry["settings"].append({"setting": c[SETTING], "values": {}, "labels": {}})
    return list(out.values())


# --------------------------------------------------------------------------- reading
def _key(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    text = key if _BARE_KEY.match(str(key)) else json.dumps(str(key))
    return f"{path}.{text}" if path else text


def _type(value) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _show(value) -> str:
    text = repr(value) if not isinstance(value, dict | list) else json.dumps(value, default=str)
    return text if len(text) <= 60 else text[:57] + "..."


class _Checker:
    """Collects every mistake, each under its key path."""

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
                self.add(_key(path, key), f"unknown key, expected one of {', '.join(allowed)}")

    def table(self, path: str, value) -> dict | None:
        if isinstance(value, dict):
            return value
        self.add(path, f"expected a table, got {_type(value)} {_show(value)}")
        return None

    def integer(self, path: str, value, low: int, high: int) -> int | None:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            self.add(path, f"expected an integer from {low} to {high}, got {_show(value)}")
            return None
        return value

    def string(self, path: str, value) -> str | None:
        if not isinstance(value, str) or not value.strip():
            self.add(path, f"expected a non-empty string, got {_type(value)} {_show(value)}")
            return None
        return value


# --------------------------------------------------------------------------- grid arrays
_KIND_GROUP = {"number": "number", "boolean": "boolean", "string": "schedule",
               "table": "schedule"}


def _kind(value) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, dict):
        return "table"
    if isinstance(value, list):
        return "list"
    return "other"


def _grid_problems(path: str, values: list, schedules: bool = False) -> list[tuple[str, str]]:
    """What is wrong with the shape of a grid array (not with its values): empty, an array
    inside, values of more than one kind (``schedules``: alpha or epsilon, whose strings and
    tables are one kind). Each as (key path, message)."""
    if not values:
        return [(path, "expected at least one value, got an empty list")]
    nested = [(_key(path, j), f"expected one value, got a list {_show(v)}; a grid is one flat "
               "list of values") for j, v in enumerate(values) if isinstance(v, list)]
    if nested:
        return nested
    kinds = list(dict.fromkeys(_kind(v) for v in values))
    groups = {_KIND_GROUP[k] if schedules else k for k in kinds if k in _KIND_GROUP}
    if len(groups) > 1:
        named = " and ".join(f"{k}s" for k in kinds if k in _KIND_GROUP)
        hint = (" (write every schedule as a string or a table: \"0.1\", \"visit_count\", "
                "{ kind = ... })" if schedules else "")
        return [(path, f"expected values of one kind, got {named} {_show(values)}{hint}")]
    return []


def _check_grid(path: str, values: list, chk: _Checker, schedules: bool = False) -> bool:
    problems = _grid_problems(path, values, schedules)
    for p, message in problems:
        chk.add(p, message)
    return not problems


def _check_distinct_labels(path: str, labels: list[str], chk: _Checker) -> bool:
    seen: dict[str, int] = {}
    ok = True
    for j, label in enumerate(labels):
        if label in seen:
            chk.add(_key(path, j), f"value {label} given twice (also at [{seen[label]}]); each "
                    "value of a grid must differ")
            ok = False
        else:
            seen[label] = j
    return ok


def _is_no_limit(value) -> bool:
    return isinstance(value, str) and value.strip().lower() == NO_LIMIT


def _lake_axis(path: str, value, high: int, chk: _Checker,
               no_limit: bool = False) -> tuple[list | None, bool]:
    """``episodes`` or ``max_steps``: (the values, or None if wrong; whether it is an axis).
    With ``no_limit`` (``max_steps``) a value may also be ``"none"``, kept as :data:`NO_LIMIT`
    (an array may mix it with integers)."""

    def one(p, v):
        if no_limit and _is_no_limit(v):
            return NO_LIMIT
        if no_limit and (isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= high):
            chk.add(p, f"expected an integer from 1 to {high} or \"none\" (no step limit), got "
                    f"{_show(v)}")
            return None
        return chk.integer(p, v, 1, high)

    if not isinstance(value, list):
        v = one(path, value)
        return ([v] if v is not None else None), False
    problems = _grid_problems(path, value)
    if no_limit and value and not any(isinstance(v, list) for v in value):
        problems = []  # "none" mixes with integers; one() checks each value's kind
    for p, message in problems:
        chk.add(p, message)
    if problems:
        return None, True
    out = [one(_key(path, j), v) for j, v in enumerate(value)]
    good = [v for v in out if v is not None]
    if len(good) < len(out) or not _check_distinct_labels(path, [str(v) for v in good], chk):
        return None, True
    return good, True


def read_study(path, seeds: int | None = None) -> Study:
    """Read and validate the study file at ``path`` (see the module docstring for the schema).

    ``seeds`` (an integer N ≥ 1) replaces the file's seeds by 0..N-1. Raises :class:`StudyError`
    listing every mistake, with nothing run."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise StudyError(repr(str(path)), ["no such file"]) from None
    except IsADirectoryError:
        raise StudyError(repr(str(path)), ["is a directory, expected a .toml file"]) from None
    except OSError as exc:
        raise StudyError(repr(str(path)), [f"cannot read it ({exc.strerror or exc})"]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise StudyError(repr(str(path)), [f"not UTF-8 text (byte {exc.start})"]) from None
    return parse_study(text, base=path.parent, default_name=path.stem, source=repr(str(path)),
                       seeds=seeds, source_path=str(path))


def parse_study(text: str, *, base: str | Path = ".", default_name: str = "study",
                source: str = "file", seeds: int | None = None,
                source_path: str | None = None) -> Study:
    """Validate the TOML ``text`` of a study; map files are read relative to ``base``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(source, [f"malformed TOML: {exc}"]) from None
    chk = _Checker()
    study = _resolve(data, Path(base), default_name, chk, seeds)
    if chk.errors:
        raise StudyError(source, chk.errors)
    return Study(**study, source_text=text, source_path=source_path)


def _resolve(data: dict, base: Path, default_name: str, chk: _Checker, seeds_override):
    chk.unknown("", data, TOP_KEYS)
    for key in ("seeds", "algorithms", "lakes"):
        if key not in data:
            chk.add(key, "missing (required)")

    name = default_name
    if "name" in data:
        name = chk.string("name", data["name"]) or default_name
    description = data.get("description", "")
    if not isinstance(description, str):
        chk.add("description", f"expected a string, got {_type(description)}")
        description = ""
    traces = data.get("traces", TRACES[0])
    if not isinstance(traces, str) or traces not in TRACES:
        chk.add("traces", f"expected 'binned' (learning curves) or 'full' (every episode), got "
                f"{_show(traces)}")
        traces = TRACES[0]

    seeds = _seeds(data.get("seeds"), chk) if "seeds" in data else ()
    if seeds_override is not None:
        n = chk.integer("--seeds", seeds_override, 1, 1_000_000)
        seeds = tuple(range(n)) if n else seeds

    algorithms = _algorithms(data.get("algorithms"), chk) if "algorithms" in data else ()

    top: dict[str, tuple[list[int] | None, bool]] = {}
    for key, high in (("episodes", MAX_EPISODES), ("max_steps", MAX_STEPS)):
        if key in data:
            top[key] = _lake_axis(key, data[key], high, chk, key == "max_steps")
    top_cap = None
    if "step_cap" in data:
        top_cap = chk.integer("step_cap", data["step_cap"], 1, MAX_STEPS)

    lakes = _lakes(data.get("lakes"), base, chk, top, top_cap) if "lakes" in data else []
    if "step_cap" in data and lakes and not any(
            NO_LIMIT in (lake["max_steps"] or ()) for lake in lakes):
        chk.add("step_cap", 'applies only where max_steps = "none" (no step limit), and no '
                "lake has it")
    environments = _environments(data.get("environments", {"original": {}}), chk)

    # Hyperparameter layers: (source path, table) per (lake, algorithm), lowest first.
    hp = data.get("hyperparameters", {})
    layers_global, layers_lake = _hyperparameter_tables(hp, lakes, algorithms, chk)

    # Models: one per (lake, environment); checks rewards × actions × slip × map together.
    deterministic: dict[tuple[int, int], bool] = {}
    for li, lake in enumerate(lakes):
        for ei, env in enumerate(environments):
            if lake["lakemap"] is None or env is None:
                continue
            try:
                model = TabularModel.from_lake(lake["lakemap"], rewards=env["rewards"],
                                               actions=env["actions"], slip=env["slip"])
            except ValueError as exc:
                chk.add(f"environments.{env['name']}", str(exc))
                continue
            deterministic[li, ei] = model.is_deterministic

    if not lakes:  # still check the hyperparameters, against a stand-in lake
        for algorithm in algorithms or ("mc",):
            _plan(algorithm, {"lakemap": None, "episodes": [1], "max_steps": [1],
                              "episodes_grid": False, "max_steps_grid": False,
                              "path": "lakes[0]", "name": ""}, layers_global, {}, chk)
    # With no valid algorithm (already an error) check the tables as Monte Carlo's, which
    # accepts every key, so their mistakes are reported too.
    plans = {(li, algorithm): _plan(algorithm, lake, layers_global, layers_lake.get(li, {}), chk)
             for li, lake in enumerate(lakes) for algorithm in algorithms or ("mc",)}

    # Count the runs from the axis lengths before building anything.
    n_cells = 0
    for (li, _algorithm), plan in plans.items():
        if plan is not None:
            n_envs = sum((li, ei) in deterministic for ei in range(len(environments)))
            n_cells += math.prod(len(v) for v in plan["values"].values()) * n_envs
    n_runs = n_cells * max(1, len(seeds))
    if n_runs > MAX_RUNS:
        chk.add("", f"too many runs: the grid gives {n_runs} ({n_cells} cells × "
                f"{max(1, len(seeds))} seeds), more than the limit of {MAX_RUNS}; use fewer "
                "grid values, lakes or seeds")

    out_lakes = [_lake_out(lake) for lake in lakes if lake["lakemap"] is not None]
    cells: list[dict] = []
    settings: list[dict] = []
    if not chk.errors:  # every plan is complete and the grid is within the limit
        cells, settings = _materialise(lakes, environments, algorithms, plans, deterministic)
    return {"name": name, "description": description, "seeds": tuple(seeds),
            "algorithms": tuple(algorithms), "lakes": tuple(out_lakes),
            "environments": tuple(e for e in environments if e), "cells": tuple(cells),
            "settings": tuple(settings), "traces": traces}


def _lake_out(lake: dict) -> dict:
    """A lake as listed in :attr:`Study.lakes` (an axis as a list, a single value as itself)."""
    out = {"name": lake["name"], "map": list(lake["lakemap"].rows), "source": lake["source"]}
    for key in ("episodes", "max_steps"):
        out[key] = list(lake[key]) if lake[f"{key}_grid"] else lake[key][0]
    if NO_LIMIT in lake["max_steps"]:  # only then: a lake without it is listed as before
        out["step_cap"] = _step_cap(lake)
    if lake["random"] is not None:
        out["random"] = dict(lake["random"])
    return out


def _seeds(value, chk: _Checker, path: str = "seeds", most: int = 1_000_000) -> tuple[int, ...]:
    if isinstance(value, list):
        if not value:
            chk.add(path, "expected at least one seed, got an empty list")
            return ()
        if len(value) > most:
            chk.add(path, f"expected at most {most} seeds, got {len(value)}")
            return ()
        out: dict[int, None] = {}
        for i, s in enumerate(value):
            if chk.integer(_key(path, i), s, 0, 2**63 - 1) is not None:
                if s in out:
                    chk.add(_key(path, i), f"seed {s} given twice")
                out[s] = None
        return tuple(out)
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= most:
        chk.add(path, f"expected a count N from 1 to {most} (seeds 0..N-1) or a list of "
                f"integers >= 0, got {_show(value)}")
        return ()
    return tuple(range(value))


def _algorithms(value, chk: _Checker) -> tuple[str, ...]:
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items:
        chk.add("algorithms", f"expected a non-empty list of algorithm names "
                f"({', '.join(ALGORITHMS)}), got {_show(value)}")
        return ()
    out = []
    for i, name in enumerate(items):
        path = _key("algorithms", i) if not isinstance(value, str) else "algorithms"
        try:
            algo = canonical(name)
        except ValueError:
            chk.add(path, f"unknown algorithm {_show(name)}, expected one of "
                    f"{', '.join(ALGORITHMS)}")
            continue
        if algo in out:
            chk.add(path, f"algorithm {algo!r} given twice")
            continue
        out.append(algo)
    return tuple(out)


def _lakes(value, base: Path, chk: _Checker, top: dict, top_cap: int | None = None):
    """One record per lake (a random item gives one per seed): name, map, episodes and
    max_steps (lists of values, with whether each is an axis), the item's hyperparameters."""
    if not isinstance(value, list) or not value:
        chk.add("lakes", f"expected a non-empty list of maps or tables, got {_show(value)}")
        return []
    lakes = []
    names: set[str] = set()
    reserved = set(ALGORITHMS) | set(ALIASES) | {"default"}

    def claim(name: str, where: str) -> bool:
        ok = name not in reserved and name not in names
        if name in reserved:
            chk.add(where, f"lake name {name!r} is reserved (default and the algorithm names); "
                    "set another name")
        if name in names:
            chk.add(where, f"lake name {name!r} used twice; give each lake a distinct name")
        names.add(name)
        return ok

    for i, item in enumerate(value):
        path = _key("lakes", i)
        entry = {"map": item} if isinstance(item, str) else item
        if not isinstance(entry, dict):
            chk.add(path, f"expected a map name, a map file or a table, got {_type(item)} "
                    f"{_show(item)}")
            continue
        chk.unknown(path, entry, LAKE_KEYS)
        map_path = path if isinstance(item, str) else _key(path, "map")
        name_path = _key(path, "name") if "name" in entry else map_path
        given_name = chk.string(_key(path, "name"), entry["name"]) if "name" in entry else None
        maps: list[tuple[str, LakeMap | None, dict | None]] = []  # (name, map, random info)
        if "map" not in entry:
            chk.add(map_path, "missing (required)")
            maps.append((given_name or f"lake{i}", None, None))
        elif isinstance(entry["map"], dict):
            group, drawn = _random_lakes(entry["map"], map_path, chk)
            if group is not None:
                base_name = given_name or group
                if not claim(base_name, name_path):
                    drawn = []  # its lakes' names would clash too; one line says it
                maps += [(f"{base_name}-{seed}", lakemap, {"group": base_name, **info})
                         for seed, lakemap, info in drawn]
        else:
            lakemap, default = _map(entry["map"], base, map_path, chk, i)
            maps.append((given_name or default, lakemap, None))
        for name, _, _ in maps:
            claim(name, name_path)

        axes: dict[str, tuple[list[int] | None, bool]] = {}
        for key, high in (("episodes", MAX_EPISODES), ("max_steps", MAX_STEPS)):
            if key in entry:
                axes[key] = _lake_axis(_key(path, key), entry[key], high, chk,
                                       key == "max_steps")
            else:
                axes[key] = top.get(key, (None, False))
        step_cap = top_cap
        if "step_cap" in entry:
            step_cap = chk.integer(_key(path, "step_cap"), entry["step_cap"], 1, MAX_STEPS)
            own = axes["max_steps"][0]
            if own is not None and NO_LIMIT not in own:
                chk.add(_key(path, "step_cap"), 'applies only where max_steps = "none" (no step '
                        "limit); this lake's max_steps has no \"none\"")
        if "episodes" not in entry and "episodes" not in top:
            chk.add(_key(path, "episodes"), "missing (give it here or at the top level)")
        hyper = None
        if "hyperparameters" in entry:
            hyper = chk.table(_key(path, "hyperparameters"), entry["hyperparameters"])
        for name, lakemap, info in maps:
            episodes, episodes_grid = axes["episodes"]
            max_steps, max_steps_grid = axes["max_steps"]
            if max_steps is None and lakemap is not None and "max_steps" not in entry and \
                    "max_steps" not in top:
                max_steps = [default_max_steps(lakemap.n_states)]
            ok = lakemap is not None and episodes is not None and max_steps is not None
            lakes.append({"name": name, "lakemap": lakemap if ok else None,
                          "source": entry.get("map") if isinstance(entry.get("map"), str)
                          else None, "random": info,
                          "episodes": episodes, "episodes_grid": episodes_grid,
                          "max_steps": max_steps, "max_steps_grid": max_steps_grid,
                          "step_cap": step_cap,
                          "hyperparameters": hyper, "path": path,
                          "group": info["group"] if info else None})
    return lakes


def _random_lakes(spec: dict, path: str, chk: _Checker):
    """``{ random = "10x10", holes = 0.25, seeds = 20 }``: (the default base name, [(seed,
    LakeMap, info)]), or (None, []) if the table is wrong."""
    chk.unknown(path, spec, RANDOM_KEYS)
    shape = None
    size = spec.get("random")
    p = _key(path, "random")
    if "random" not in spec:
        chk.add(p, "missing (required): the size, such as \"10x10\" (rows x cols) or 10")
    else:
        m = _SIZE.match(size) if isinstance(size, str) else None
        if m:
            shape = int(m.group(1)), int(m.group(2))
        elif isinstance(size, int) and not isinstance(size, bool):
            shape = size, size
        if shape is None or not all(2 <= s <= MAX_RANDOM_SIDE for s in shape):
            chk.add(p, f"expected a size such as \"10x10\" (rows x cols) or an integer, each "
                    f"side from 2 to {MAX_RANDOM_SIDE}, got {_show(size)}")
            shape = None
    holes = spec.get("holes", 0.25)
    if isinstance(holes, bool) or not isinstance(holes, int | float) or not (
            math.isfinite(holes) and 0.0 <= holes < 1.0):
        chk.add(_key(path, "holes"), f"expected a number in [0, 1), got {_show(holes)}")
        holes = None
    seeds: tuple[int, ...] = ()
    if "seeds" not in spec:
        chk.add(_key(path, "seeds"), "missing (required): a count N (seeds 0..N-1) or a list "
                "of seeds")
    else:
        seeds = _seeds(spec["seeds"], chk, _key(path, "seeds"), MAX_RANDOM_LAKES)
    if shape is None or holes is None or not seeds:
        return None, []
    drawn = []
    for seed in seeds:
        try:
            lakemap = LakeMap.random(shape, hole_fraction=holes, seed=seed)
        except MapError as exc:
            message = str(exc).removeprefix("hole_fraction: ")
            chk.add(_key(path, "holes"), f"{message} (seed {seed})" if "draws" in message
                    else message)
            return None, []
        drawn.append((seed, lakemap, {"size": f"{shape[0]}x{shape[1]}", "holes": holes,
                                      "seed": seed}))
    return f"random{shape[0]}x{shape[1]}", drawn


def _map(spec, base: Path, path: str, chk: _Checker, index: int):
    default = f"lake{index}"
    try:
        if isinstance(spec, str):
            if "\n" in spec:
                return LakeMap.parse(spec), default
            if spec in BUILTIN_NAMES:
                return LakeMap.builtin(spec), spec
            if not spec.strip():
                chk.add(path, "expected a built-in map name, a map file or rows, got ''")
                return None, default
            file = Path(spec) if Path(spec).is_absolute() else base / spec
            if not file.exists():
                chk.add(path, f"{spec!r} is neither a built-in map ({', '.join(BUILTIN_NAMES)}) "
                        f"nor a map file (looked for {str(file)!r})")
                return None, Path(spec).stem or default
            return LakeMap.load(file), Path(spec).stem or default
        if isinstance(spec, list):
            return LakeMap.parse(spec), default
    except MapError as exc:
        chk.add(path, str(exc))
        return None, default
    chk.add(path, f"expected a built-in map name, a map file, a list of rows or a random-lake "
            f"table {{ random = \"10x10\", seeds = N }}, got {_type(spec)} {_show(spec)}")
    return None, default


def _environments(value, chk: _Checker) -> list[dict]:
    if not isinstance(value, dict) or not value:
        chk.add("environments", f"expected a table of name = {{ rewards, actions, slip }}, got "
                f"{_type(value)} {_show(value)}")
        return []
    out: list[dict] = []
    for name, variant in value.items():
        path = _key("environments", name)
        if not isinstance(variant, dict):
            chk.add(path, f"expected a table such as {{ rewards = \"original\", actions = "
                    f"\"all\" }}, got {_type(variant)} {_show(variant)}")
            continue
        chk.unknown(path, variant, ENV_KEYS)
        axes = {}
        for key, default in (("rewards", "original"), ("actions", "all"), ("slip", 0.0)):
            v = variant.get(key, default)
            grid = isinstance(v, list) and not (key == "rewards" and _is_triple(v))
            values = v if grid else [v]
            if grid and not values:
                chk.add(_key(path, key), "expected at least one value, got an empty list")
            good = []
            for j, item in enumerate(values):
                p = _key(_key(path, key), j) if grid else _key(path, key)
                checked = _env_value(key, item, p, chk)
                if checked is not None:
                    good.append(checked)
            axes[key] = (grid, good)
        if any(not vals for _, vals in axes.values()):
            continue
        for combo in itertools.product(*(vals for _, vals in axes.values())):
            env = dict(zip(axes, combo, strict=True))
            label = ",".join(f"{k}={_label(env[k])}" for k, (grid, _) in axes.items() if grid)
            out.append({"name": f"{name}[{label}]" if label else name, **env})
    names = [e["name"] for e in out if e]
    for n in names:
        if names.count(n) > 1:
            chk.add(_key("environments", n), "environment name produced twice by the grid")
    return out


def _is_triple(v) -> bool:
    return len(v) == 3 and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)


def _label(v) -> str:
    if isinstance(v, list):
        return "(" + ",".join(f"{x:g}" for x in v) + ")"
    return f"{v:g}" if isinstance(v, float) else str(v)


def _env_value(key, value, path, chk: _Checker):
    if key == "rewards":
        try:  # a scheme's name or [goal, hole, step]; anything else is refused
            triple = resolve_rewards(value)
        except ValueError:
            chk.add(path, f"expected 'original', 'reshaped' or [goal, hole, step] finite "
                    f"numbers, got {_show(value)}")
            return None
        return value if isinstance(value, str) else list(triple)
    if key == "actions":
        if value in ACTION_SETS:
            return value
        chk.add(path, f"expected 'all' or 'valid', got {_show(value)}")
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and 0.0 <= value <= 1.0):
        chk.add(path, f"expected a probability in [0, 1], got {_show(value)}")
        return None
    return float(value)


def _hyperparameter_tables(hp, lakes, algorithms, chk: _Checker):
    """The layers of hyperparameters: global ``default`` and per-algorithm tables, and per lake
    its ``default`` and per-algorithm tables (from ``[hyperparameters.<lake>]``, from
    ``[hyperparameters.<base name>]`` for random lakes, and the lake's own ``hyperparameters``)."""
    targets: dict[str, list[int]] = {}  # a name under [hyperparameters] -> the lakes it sets
    for li, lake in enumerate(lakes):
        targets.setdefault(lake["name"], []).append(li)
        if lake["group"] is not None:
            targets.setdefault(lake["group"], []).append(li)
    listed = list(dict.fromkeys(lake["group"] or lake["name"] for lake in lakes))
    layers_global: dict[str, list[tuple[str, dict]]] = {}
    layers_lake: dict[int, dict[str, list[tuple[str, dict]]]] = {}
    if not isinstance(hp, dict):
        chk.add("hyperparameters", f"expected a table, got {_type(hp)}")
        hp = {}

    def section(path, table, into) -> list[str]:
        """Read ``default`` / ``<algorithm>`` subtables into ``into``; return the other keys."""
        unknown = []
        for key, sub in table.items():
            p = _key(path, key)
            if key == "default":
                algo = "default"
            else:
                try:
                    algo = canonical(key)
                except ValueError:
                    unknown.append(key)
                    continue
            sub = chk.table(p, sub)
            if sub is None:
                continue
            if algo != "default" and algo not in algorithms and algorithms:
                chk.add(p, f"algorithm {algo!r} is not in the study's algorithms "
                        f"({', '.join(algorithms)})")
            _check_values(p, sub, algo, chk)
            into.setdefault(algo, []).append((p, sub))
        return unknown

    glob: dict[str, list[tuple[str, dict]]] = {}
    choices = f"default or an algorithm ({', '.join(ALGORITHMS)})"
    for key, sub in hp.items():
        p = _key("hyperparameters", key)
        if key in targets:
            sub = chk.table(p, sub)
            if sub is not None:
                for li in targets[key]:
                    for bad in section(p, sub, layers_lake.setdefault(li, {})):
                        chk.add(_key(p, bad), f"unknown key, expected {choices}")
            continue
        for _bad in section("hyperparameters", {key: sub}, glob):
            chk.add(p, f"unknown key, expected {choices} or a lake name "
                    f"({', '.join(listed) or 'none'})")
    for li, lake in enumerate(lakes):
        if lake["hyperparameters"] is not None:
            p = _key(lake["path"], "hyperparameters")
            for bad in section(p, lake["hyperparameters"], layers_lake.setdefault(li, {})):
                chk.add(_key(p, bad), f"unknown key, expected {choices}")
    for algo, items in glob.items():
        layers_global[algo] = items
    return layers_global, layers_lake


def _check_values(path: str, table: dict, algo: str, chk: _Checker) -> None:
    """Checks that need no lake: known keys, MC-only keys, the shape of grid arrays, the
    booleans."""
    for key, value in table.items():
        p = _key(path, key)
        if key not in TABLE_KEYS:
            chk.add(p, f"unknown hyperparameter, expected one of {', '.join(TABLE_KEYS)}")
            continue
        if key == "episodes":
            _lake_axis(p, value, MAX_EPISODES, chk)
            continue
        if key in MC_ONLY and algo not in ("mc", "default"):
            chk.add(p, "applies to Monte Carlo (mc) only")
        items = [(p, value)]
        if isinstance(value, list):
            if not _check_grid(p, value, chk, key in ("alpha", "epsilon")):
                continue
            items = [(_key(p, j), v) for j, v in enumerate(value)]
        if key in MC_ONLY:
            for pj, v in items:
                if not isinstance(v, bool):
                    chk.add(pj, f"expected true or false, got {_show(v)}")


class _Reported(ValueError):
    """A value already reported by :func:`_check_values`."""


_DEFAULT = object()  # a hyperparameter the file leaves to train()'s default


def _resolve_value(key: str, value, episodes: int, algorithm: str):
    """One hyperparameter value as the run config holds it, checked as train() checks it;
    ``_DEFAULT`` is train()'s default for ``episodes``. Raises ValueError."""
    if value is _DEFAULT:
        if key in ("gamma", "alpha", "epsilon"):
            value = default_hyperparameters(algorithm, episodes)[key]
        else:
            value = {"q_init": 0.0, "check_every": None}.get(key, True)
    if key == "gamma":
        return check_unit("gamma", value)
    if key in ("alpha", "epsilon"):
        # Every learner may take alpha = "visit_count" (1/n(s, a)), as train() does.
        value = _percent_episodes(value, episodes, key)
        sched = Schedule.coerce(value, key)
        sched.validate(key, 0.0, 1.0, low_open=(key == "alpha"))
        return sched.to_dict()
    if key == "q_init":
        if isinstance(value, bool) or not isinstance(value, int | float) or \
                not math.isfinite(value):
            raise ValueError(f"q_init: expected a finite number, got {value!r}")
        return float(value)
    if key == "check_every":
        return None if value is None else check_int("check_every", value, 1)
    if not isinstance(value, bool):  # MC booleans
        raise _Reported(key)
    return value


def _has_share(value) -> bool:
    return isinstance(value, dict) and isinstance(value.get("episodes"), str)


def _plan(algorithm, lake, layers_global, layers_lake, chk: _Checker) -> dict | None:
    """The grid of (lake, algorithm), checked, without building it: ``values`` maps each key
    (episodes, max_steps, then the hyperparameters) to its list of values as written (one
    unless it is an axis; ``_DEFAULT`` for train()'s default) and ``axes`` lists the axes in
    setting-id order. Each value is checked as train() checks it, errors reported at the key
    path it came from (``<key>[i]`` inside an array). None if anything is wrong."""
    merged: dict[str, tuple[str | None, object]] = {
        key: (None, _DEFAULT) for key in ("gamma", "alpha", "epsilon", "q_init", "check_every")}
    if algorithm == "mc":
        merged["first_visit"] = merged["learn_truncated"] = (None, _DEFAULT)
    layers = [layers_global.get("default", []), layers_global.get(algorithm, []),
              layers_lake.get("default", []), layers_lake.get(algorithm, [])]
    own_episodes: tuple[str, object] | None = None  # an episodes key of a hyperparameter table
    for rank, layer in enumerate(layers):
        seen: dict[str, str] = {}
        for path, table in layer:
            for key, value in table.items():
                if key not in TABLE_KEYS or (key in MC_ONLY and algorithm != "mc"):
                    continue
                if key in seen and rank >= 2:
                    chk.add(_key(path, key), f"also given at {_key(seen[key], key)}; give it "
                            "once")
                seen[key] = path
                if key == "episodes":
                    own_episodes = (_key(path, key), value)
                else:
                    merged[key] = (_key(path, key), value)
    ok = True
    episodes_values = lake["episodes"] or [1]  # a broken lake still gets its tables checked
    episodes_grid = lake["episodes_grid"]
    if own_episodes is not None:  # replaces the lake's (checked by _check_values)
        own, episodes_grid = _lake_axis(own_episodes[0], own_episodes[1], MAX_EPISODES, chk)
        ok = own is not None
        episodes_values = own or [1]
    values: dict[str, list] = {"episodes": list(episodes_values),
                               "max_steps": list(lake["max_steps"] or [1])}
    axes = ["episodes"] if episodes_grid else []
    axes += ["max_steps"] if lake["max_steps_grid"] else []
    for key, (path, value) in merged.items():
        where = path or f"{lake['path']} ({algorithm} default {key})"
        grid = isinstance(value, list)
        items: list = value if isinstance(value, list) else [value]
        if grid and _grid_problems(where, items, key in ("alpha", "epsilon")):
            ok = False  # reported by _check_values
            continue
        good = True
        for j, item in enumerate(items):
            try:
                _resolve_value(key, item, episodes_values[0], algorithm)
            except _Reported:
                good = False
            except ValueError as exc:
                message = str(exc)
                prefix = f"{key}: "
                chk.add(_key(where, j) if grid else where,
                        message[len(prefix):] if message.startswith(prefix) else message)
                good = False
        if good and grid:
            good = _check_distinct(key, where, items, episodes_values, lake, algorithm, chk)
            axes.append(key)
        ok = ok and good
        values[key] = items
    if not ok or lake["lakemap"] is None or lake["max_steps"] is None:
        return None
    return {"values": values, "axes": [key for key in AXES if key in axes]}


def _check_distinct(key, path, items, episodes_values, lake, algorithm, chk: _Checker) -> bool:
    """No value twice in a grid array: no two labels alike, and no two schedules that resolve
    to the same schedule on the lake (for any of its episode counts, if a share is involved)."""
    labels = [setting_label(v) for v in items]
    if not _check_distinct_labels(path, labels, chk):
        return False
    if key not in ("alpha", "epsilon"):
        return True  # numbers and booleans: equal values have equal labels
    share = any(_has_share(v) for v in items)  # then equality depends on the lake's episodes
    for episodes in episodes_values if share else episodes_values[:1]:
        seen: dict[str, int] = {}
        for j, item in enumerate(items):
            resolved = _resolve_value(key, item, episodes, algorithm)
            text = canonical_json(resolved)
            if text in seen:
                on = f" on lake {lake['name']!r} with {episodes} episodes" if share else ""
                chk.add(_key(path, j), f"the same schedule as [{seen[text]}]{on} "
                        f"({Schedule.coerce(resolved, key)}); each value of a grid must differ")
                return False
            seen[text] = j
    return True


def _materialise(lakes, environments, algorithms, plans, deterministic):
    """The cells in grid order (lake, environment, algorithm, setting) and the settings of each
    (lake, algorithm). Only called for a checked study within :data:`MAX_RUNS`."""
    cells: list[dict] = []
    settings: list[dict] = []
    lake_names = {lake["name"] for lake in lakes if lake["lakemap"] is not None}
    for li, lake in enumerate(lakes):
        if lake["name"] not in lake_names:
            continue
        rows = list(lake["lakemap"].rows)
        per_algorithm = {}
        for algorithm in algorithms:
            plan = plans[li, algorithm]
            grid = _grid_points(plan, algorithm)
            per_algorithm[algorithm] = grid
            settings.append({"lake": lake["name"], "algorithm": algorithm,
                             "axes": list(plan["axes"]),
                             "settings": [{"setting": sid, "values": vals, "labels": labels}
                                          for sid, vals, labels, _ in grid]})
        for ei, env in enumerate(environments):
            if (li, ei) not in deterministic:
                continue
            det = deterministic[li, ei]
            for algorithm in algorithms:
                for sid, _, _, hyper in per_algorithm[algorithm]:
                    cell = {"lake": lake["name"], "map": rows, "environment": env["name"],
                            "rewards": env["rewards"], "actions": env["actions"],
                            "slip": env["slip"], "algorithm": algorithm, SETTING: sid, **hyper}
                    if cell["check_every"] is None:  # train()'s own default
                        cell["check_every"] = 1 if det else max(1, cell["episodes"] // 1000)
                    if cell["max_steps"] is None:  # no step limit: the cap is part of the run
                        cell["step_cap"] = _step_cap(lake)
                    cells.append(cell)
    return cells, settings


def _step_cap(lake: dict) -> int:
    """The safety cap of a lake's runs without a step limit."""
    return DEFAULT_STEP_CAP if lake.get("step_cap") is None else int(lake["step_cap"])


def _grid_points(plan: dict, algorithm: str) -> list[tuple[str, dict, dict, dict]]:
    """(setting id, axis values as written, labels, resolved hyperparameters) of each point of
    a plan's grid, in grid order (the product of the axes, the last varying fastest)."""
    values, axes = plan["values"], plan["axes"]
    labels = {key: [setting_label(v) for v in values[key]] for key in axes}
    resolved: dict[tuple[str, int, int], object] = {}
    points = []
    for index in itertools.product(*(range(len(values[key])) for key in axes)):
        pick = dict(zip(axes, index, strict=True))
        episodes = values["episodes"][pick.get("episodes", 0)]
        max_steps = values["max_steps"][pick.get("max_steps", 0)]
        hyper = {"episodes": episodes, "max_steps": None if max_steps == NO_LIMIT else max_steps}
        for key, items in values.items():
            if key in ("episodes", "max_steps"):
                continue
            j = pick.get(key, 0)
            memo = (key, j, episodes if key in ("alpha", "epsilon") else 0)
            if memo not in resolved:
                resolved[memo] = _resolve_value(key, items[j], episodes, algorithm)
            hyper[key] = resolved[memo]
        point_labels = {key: labels[key][pick[key]] for key in axes}
        points.append((_setting_id(point_labels), {key: values[key][pick[key]] for key in axes},
                       point_labels, hyper))
    return points


def _percent_episodes(value, episodes: int, name: str):
    """A linear schedule's ``episodes = "50%"`` as a share of the lake's episodes."""
    if isinstance(value, dict) and isinstance(value.get("episodes"), str):
        m = _PERCENT.match(value["episodes"])
        if not m:
            raise ValueError(f"{name}: linear episodes must be an integer >= 1 or a share of the "
                             f"lake's episodes such as '50%', got {value['episodes']!r}")
        share = float(m.group(1))
        if not 0.0 < share <= 100.0:
            raise ValueError(f"{name}: linear episodes share must be in (0%, 100%], got "
                             f"{value['episodes']!r}")
        return {**value, "episodes": max(1, round(episodes * share / 100.0))}
    if isinstance(value, dict):
        eps = value.get("episodes")
        if eps is not None and (isinstance(eps, bool) or not isinstance(eps, int)):
            raise ValueError(f"{name}: linear episodes must be an integer >= 1 or a share such as "
                             f"'50%', got {eps!r}")
        for k, v in value.items():
            if k not in ("kind", "episodes") and (isinstance(v, bool) or
                                                   not isinstance(v, int | float)):
                raise ValueError(f"{name}: schedule field {k!r} must be a number, got {v!r}")
        if "kind" in value and not isinstance(value["kind"], str):
            raise ValueError(f"{name}: schedule kind must be a string, got {value['kind']!r}")
    elif isinstance(value, list):
        raise ValueError(f"{name}: expected a number or a schedule, got a list {value!r}")
    return value
