"""Study files: TOML in, a validated grid of fully resolved runs out.

A study is lakes × environments × algorithms × seeds. Every run is one call of
:func:`frozenlab.train` with keyword arguments resolved here, so a run is a pure function of its
resolved config, and its id is a short hash of that config's canonical JSON.

Schema
======

Top level (``name`` and ``description`` optional; ``seeds``, ``algorithms`` and ``lakes``
required)::

    name        = "report"          # default: the file's stem
    description = "..."             # free text, kept in study.json
    seeds       = 20                # N ≥ 1 → seeds 0..N-1, or a list of distinct integers ≥ 0
    algorithms  = ["mc", "sarsa", "q_learning"]   # or one name; aliases such as "q-learning" ok
    episodes    = 5000              # default for every lake (optional)
    max_steps   = 100               # default for every lake (optional; else train()'s default,
                                    # max(100, 2 · states))

``lakes`` is a list. An item is either a map string (a built-in name such as ``"4x4"`` or a map
file, relative to the study file) or a table::

    [[lakes]]
    map       = "4x4"               # built-in name, file path, or a list of rows ["SFFF", ...]
    name      = "small"             # label of the lake in the results; default: the map string
                                    # (a file's stem), or "lake<i>" for rows
    episodes  = 3000                # required unless given at the top level
    max_steps = 100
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

A schedule is a number, a string (``"linear:1:0.01:5000"``, ``"visit_count"``) or a table
``{ kind = "constant" | "linear" | "exponential" | "visit_count", ... }`` as
:meth:`frozenlab.schedules.Schedule.coerce` reads it. In a linear schedule ``episodes`` may also
be a share of the lake's episodes, ``"50%"``, so one table serves lakes of different lengths.

Seeds
=====

A run's seed is the study's seed itself: run ``(lake, environment, algorithm, seed)`` calls
``train(..., seed=seed)``, which seeds its generator with ``numpy.random.SeedSequence(seed)``.
Runs of one seed in different cells therefore share their random stream (common random numbers:
the comparison between environments and algorithms is paired, which lowers its variance), and a
stored run can be recomputed by calling :func:`frozenlab.train` with its stored kwargs.

Validation
==========

:func:`read_study` checks the whole file before anything runs and collects every mistake with
its key path (``lakes[1].episodes: expected an integer from 1 to 100000000, got -5``);
hyperparameters are checked with the checks :func:`frozenlab.train` itself uses
(``Schedule.coerce(...).validate(...)``, the same γ and integer checks), for every (lake,
algorithm) they resolve to. If anything is wrong it raises one :class:`StudyError` listing them
all; the command line prints them on one line, separated by ``; ``.
"""

from __future__ import annotations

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
from ..model import ACTION_SETS, TabularModel, default_max_steps, resolve_rewards
from ..schedules import Schedule
from ..validate import check_int, check_unit

__all__ = ["Study", "StudyError", "read_study", "parse_study", "run_id", "canonical_json",
           "HYPERPARAMETERS", "MAX_EPISODES", "MAX_STEPS"]

MAX_EPISODES = 100_000_000
MAX_STEPS = 10_000_000
TOP_KEYS = ("name", "description", "seeds", "algorithms", "episodes", "max_steps", "lakes",
            "environments", "hyperparameters")
LAKE_KEYS = ("map", "name", "episodes", "max_steps", "hyperparameters")
ENV_KEYS = ("rewards", "actions", "slip")
HYPERPARAMETERS = ("gamma", "alpha", "epsilon", "q_init", "check_every", "first_visit",
                   "learn_truncated")
MC_ONLY = ("first_visit", "learn_truncated")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_PERCENT = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*%\s*$")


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


def run_id(config: dict) -> str:
    """The run's id: the first 16 hex digits of the SHA-256 of its config's canonical JSON."""
    return _digest(config)


def train_kwargs(config: dict) -> dict:
    """``frozenlab.train`` keyword arguments of a resolved run config (``env`` is the lake)."""
    kw = {k: v for k, v in config.items() if k not in ("lake", "environment", "map")}
    kw["env"] = LakeMap.parse(config["map"])
    if isinstance(kw["rewards"], list):
        kw["rewards"] = tuple(kw["rewards"])
    kw["alpha"] = dict(kw["alpha"])
    kw["epsilon"] = dict(kw["epsilon"])
    return kw


# --------------------------------------------------------------------------- the resolved study
@dataclass(frozen=True)
class Study:
    """A validated study: its lakes, environments, algorithms, seeds and one config per cell
    (lake × environment × algorithm); :attr:`runs` adds the seeds."""

    name: str
    description: str
    seeds: tuple[int, ...]
    algorithms: tuple[str, ...]
    lakes: tuple[dict, ...]          # {"name", "map" (rows), "source", "episodes", "max_steps"}
    environments: tuple[dict, ...]   # {"name", "rewards", "actions", "slip"}
    cells: tuple[dict, ...]          # run configs without "seed", in grid order
    source_text: str = field(default="", repr=False, compare=False)
    source_path: str | None = field(default=None, compare=False)

    @property
    def fingerprint(self) -> str:
        """Hash of everything but the seeds: a results directory accepts a rerun with other
        seeds of the same study (it grows), and refuses any other study."""
        return _digest({"name": self.name, "cells": list(self.cells)})

    @property
    def runs(self) -> list[dict]:
        """Every run's resolved config (``cells`` × ``seeds``), seeds innermost."""
        return [{**cell, "seed": seed} for cell in self.cells for seed in self.seeds]

    def with_seeds(self, seeds) -> Study:
        seeds = tuple(sorted(set(int(s) for s in seeds)))
        return Study(self.name, self.description, seeds, self.algorithms, self.lakes,
                     self.environments, self.cells, self.source_text, self.source_path)

    def to_dict(self) -> dict:
        """The resolved study as stored in ``study.json`` (plus its fingerprint and run ids)."""
        runs = self.runs
        return {"format": "frozenlab.study/1", "name": self.name,
                "description": self.description, "fingerprint": self.fingerprint,
                "seeds": list(self.seeds), "algorithms": list(self.algorithms),
                "lakes": [dict(x) for x in self.lakes],
                "environments": [dict(x) for x in self.environments],
                "cells": [dict(c) for c in self.cells],
                "runs": [{"run_id": run_id(r), **r} for r in runs]}

    @classmethod
    def from_dict(cls, data: dict) -> Study:
        return cls(data["name"], data.get("description", ""), tuple(data["seeds"]),
                   tuple(data["algorithms"]), tuple(data["lakes"]), tuple(data["environments"]),
                   tuple(data["cells"]))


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

    def add(self, path: str, message: str) -> None:
        text = f"{path}: {message}" if path else message
        if text not in self.errors:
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

    seeds = _seeds(data.get("seeds"), chk) if "seeds" in data else ()
    if seeds_override is not None:
        n = chk.integer("--seeds", seeds_override, 1, 1_000_000)
        seeds = tuple(range(n)) if n else seeds

    algorithms = _algorithms(data.get("algorithms"), chk) if "algorithms" in data else ()

    top_episodes = top_max_steps = None
    if "episodes" in data:
        top_episodes = chk.integer("episodes", data["episodes"], 1, MAX_EPISODES)
    if "max_steps" in data:
        top_max_steps = chk.integer("max_steps", data["max_steps"], 1, MAX_STEPS)

    lakes = _lakes(data.get("lakes"), base, chk, "episodes" in data, top_episodes,
                   top_max_steps) if "lakes" in data else []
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
            _hyperparameters(algorithm, {"lakemap": None, "episodes": 1, "max_steps": 1,
                                         "path": "lakes[0]", "name": ""},
                             layers_global, {}, chk)
    cells = []
    out_lakes = []
    for li, lake in enumerate(lakes):
        if lake["lakemap"] is not None:
            out_lakes.append({"name": lake["name"], "map": list(lake["lakemap"].rows),
                              "source": lake["source"], "episodes": lake["episodes"],
                              "max_steps": lake["max_steps"]})
        # With no valid algorithm (already an error) check the tables as Monte Carlo's, which
        # accepts every key, so their mistakes are reported too.
        for algorithm in algorithms or ("mc",):
            hyper = _hyperparameters(algorithm, lake, layers_global, layers_lake.get(li, {}),
                                     chk)
            for ei, env in enumerate(environments):
                if (li, ei) not in deterministic or hyper is None:
                    continue
                cell = {"lake": lake["name"], "map": list(lake["lakemap"].rows),
                        "environment": env["name"], "rewards": env["rewards"],
                        "actions": env["actions"], "slip": env["slip"],
                        "algorithm": algorithm, **hyper}
                if cell["check_every"] is None:  # train()'s own default
                    cell["check_every"] = 1 if deterministic[li, ei] else max(
                        1, cell["episodes"] // 1000)
                cells.append(cell)
    # grid order: lake, environment, algorithm
    order = {(c["lake"], c["environment"], c["algorithm"]): c for c in cells}
    cells = [order[key] for key in sorted(order, key=lambda k: (
        [x["name"] for x in out_lakes].index(k[0]),
        [e["name"] for e in environments if e].index(k[1]),
        (algorithms or ("mc",)).index(k[2])))]
    return {"name": name, "description": description, "seeds": tuple(seeds),
            "algorithms": tuple(algorithms), "lakes": tuple(out_lakes),
            "environments": tuple(e for e in environments if e), "cells": tuple(cells)}


def _seeds(value, chk: _Checker) -> tuple[int, ...]:
    if isinstance(value, list):
        if not value:
            chk.add("seeds", "expected at least one seed, got an empty list")
            return ()
        out = []
        for i, s in enumerate(value):
            if chk.integer(_key("seeds", i), s, 0, 2**63 - 1) is not None:
                if s in out:
                    chk.add(_key("seeds", i), f"seed {s} given twice")
                out.append(s)
        return tuple(out)
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 1_000_000:
        chk.add("seeds", f"expected a count N from 1 to 1000000 (seeds 0..N-1) or a list of "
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


def _lakes(value, base: Path, chk: _Checker, has_top_episodes, top_episodes, top_max_steps):
    if not isinstance(value, list) or not value:
        chk.add("lakes", f"expected a non-empty list of maps or tables, got {_show(value)}")
        return []
    lakes = []
    names: list[str] = []
    reserved = set(ALGORITHMS) | set(ALIASES) | {"default"}
    for i, item in enumerate(value):
        path = _key("lakes", i)
        entry = {"map": item} if isinstance(item, str) else item
        if not isinstance(entry, dict):
            chk.add(path, f"expected a map name, a map file or a table, got {_type(item)} "
                    f"{_show(item)}")
            continue
        chk.unknown(path, entry, LAKE_KEYS)
        map_path = path if isinstance(item, str) else _key(path, "map")
        lakemap, default = None, f"lake{i}"
        if "map" not in entry:
            chk.add(map_path, "missing (required)")
        else:
            lakemap, default = _map(entry["map"], base, map_path, chk, i)
        name = default
        if "name" in entry:
            name = chk.string(_key(path, "name"), entry["name"]) or default
        if name in reserved:
            chk.add(_key(path, "name") if "name" in entry else map_path,
                    f"lake name {name!r} is reserved (default and the algorithm names); set "
                    "another name")
        if name in names:
            chk.add(_key(path, "name") if "name" in entry else map_path,
                    f"lake name {name!r} used twice; give each lake a distinct name")
        names.append(name)
        episodes = top_episodes
        if "episodes" in entry:
            episodes = chk.integer(_key(path, "episodes"), entry["episodes"], 1, MAX_EPISODES)
        elif not has_top_episodes:
            chk.add(_key(path, "episodes"), "missing (give it here or at the top level)")
        max_steps = top_max_steps
        if "max_steps" in entry:
            max_steps = chk.integer(_key(path, "max_steps"), entry["max_steps"], 1, MAX_STEPS)
        if max_steps is None and lakemap is not None and "max_steps" not in entry:
            max_steps = default_max_steps(lakemap.n_states)
        hyper = None
        if "hyperparameters" in entry:
            hyper = chk.table(_key(path, "hyperparameters"), entry["hyperparameters"])
        ok = lakemap is not None and episodes is not None and max_steps is not None
        lakes.append({"name": name, "lakemap": lakemap if ok else None,
                      "source": entry.get("map") if isinstance(entry.get("map"), str) else None,
                      "episodes": episodes, "max_steps": max_steps, "hyperparameters": hyper,
                      "path": path})
    return lakes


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
    chk.add(path, f"expected a built-in map name, a map file or a list of rows, got "
            f"{_type(spec)} {_show(spec)}")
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
    its ``default`` and per-algorithm tables (from ``[hyperparameters.<lake>]`` and the lake's
    own ``hyperparameters``)."""
    lake_names = [lake["name"] for lake in lakes]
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
        if key in lake_names:
            sub = chk.table(p, sub)
            if sub is not None:
                li = lake_names.index(key)
                for bad in section(p, sub, layers_lake.setdefault(li, {})):
                    chk.add(_key(p, bad), f"unknown key, expected {choices}")
            continue
        for _bad in section("hyperparameters", {key: sub}, glob):
            chk.add(p, f"unknown key, expected {choices} or a lake name "
                    f"({', '.join(lake_names) or 'none'})")
    for li, lake in enumerate(lakes):
        if lake["hyperparameters"] is not None:
            p = _key(lake["path"], "hyperparameters")
            for bad in section(p, lake["hyperparameters"], layers_lake.setdefault(li, {})):
                chk.add(_key(p, bad), f"unknown key, expected {choices}")
    for algo, items in glob.items():
        layers_global[algo] = items
    return layers_global, layers_lake


def _check_values(path: str, table: dict, algo: str, chk: _Checker) -> None:
    """Checks that need no lake: known keys, MC-only keys, plain types."""
    for key, value in table.items():
        p = _key(path, key)
        if key not in HYPERPARAMETERS:
            chk.add(p, f"unknown hyperparameter, expected one of {', '.join(HYPERPARAMETERS)}")
        elif key in MC_ONLY:
            if algo not in ("mc", "default"):
                chk.add(p, "applies to Monte Carlo (mc) only")
            if not isinstance(value, bool):
                chk.add(p, f"expected true or false, got {_show(value)}")


def _hyperparameters(algorithm, lake, layers_global, layers_lake, chk: _Checker):
    """The resolved hyperparameters of (lake, algorithm), each checked as train() checks it,
    errors reported at the key path the value came from."""
    episodes = lake["episodes"] or 1  # a broken lake still gets its hyperparameters checked
    merged: dict[str, tuple[str | None, object]] = {}
    defaults = default_hyperparameters(algorithm, episodes)
    for key in ("gamma", "alpha", "epsilon"):
        merged[key] = (None, defaults[key])
    merged["q_init"] = (None, 0.0)
    merged["check_every"] = (None, None)
    if algorithm == "mc":
        merged["first_visit"] = (None, True)
        merged["learn_truncated"] = (None, True)
    layers = [layers_global.get("default", []), layers_global.get(algorithm, []),
              layers_lake.get("default", []), layers_lake.get(algorithm, [])]
    for rank, layer in enumerate(layers):
        seen: dict[str, str] = {}
        for path, table in layer:
            for key, value in table.items():
                if key not in HYPERPARAMETERS or (key in MC_ONLY and algorithm != "mc"):
                    continue
                if key in seen and rank >= 2:
                    chk.add(_key(path, key), f"also given at {_key(seen[key], key)}; give it "
                            "once")
                seen[key] = path
                merged[key] = (_key(path, key), value)
    ok = True
    out = {"episodes": episodes, "max_steps": lake["max_steps"]}
    for key, (path, value) in merged.items():
        where = path or f"{lake['path']} ({algorithm} default {key})"
        try:
            if key == "gamma":
                out[key] = check_unit("gamma", value)
            elif key in ("alpha", "epsilon"):
                # Every learner may take alpha = "visit_count" (1/n(s, a)), as train() does.
                value = _percent_episodes(value, episodes, key)
                sched = Schedule.coerce(value, key)
                sched.validate(key, 0.0, 1.0, low_open=(key == "alpha"))
                out[key] = sched.to_dict()
            elif key == "q_init":
                if isinstance(value, bool) or not isinstance(value, int | float) or \
                        not math.isfinite(value):
                    raise ValueError(f"q_init: expected a finite number, got {value!r}")
                out[key] = float(value)
            elif key == "check_every":
                out[key] = None if value is None else check_int("check_every", value, 1)
            else:  # MC booleans
                if not isinstance(value, bool):
                    ok = False
                    continue
                out[key] = value
        except ValueError as exc:
            message = str(exc)
            prefix = f"{key}: "
            chk.add(where, message[len(prefix):] if message.startswith(prefix) else message)
            ok = False
    return out if ok and lake["lakemap"] is not None else None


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
