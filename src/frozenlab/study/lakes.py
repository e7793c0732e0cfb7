"""The lakes and environments of a study file, resolved and checked: each ``[[lakes]]`` item
(a map name, file, rows or random lakes) with its ``episodes``, ``max_steps`` and ``step_cap``,
each ``[environments]`` variant (a grid of rewards × actions × slip), and the model of every
(lake, environment)."""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

from ..algorithms import ALGORITHMS, ALIASES
from ..maps import BUILTIN_NAMES, LakeMap, MapError
from ..model import ACTION_SETS, TabularModel, resolve_rewards
from ..step_limit import DEFAULT_STEP_CAP, NO_LIMIT, check_step_limit, default_max_steps
from ..validate import show
from .checker import Checker, check_distinct_labels, grid_problems, key_path, kind_phrase

__all__ = ["MAX_EPISODES", "LAKE_KEYS", "RANDOM_KEYS", "ENV_KEYS", "read_lakes",
           "read_environments", "lake_axis", "step_cap_value", "lake_models", "listed_lake",
           "step_cap_of"]

#: The most episodes of a run.
MAX_EPISODES = 100_000_000
LAKE_KEYS = ("map", "name", "episodes", "max_steps", "step_cap", "hyperparameters")
RANDOM_KEYS = ("random", "holes", "seeds")
MAX_RANDOM_LAKES = 10_000
MAX_RANDOM_SIDE = 1000
ENV_KEYS = ("rewards", "actions", "slip")
_SIZE = re.compile(r"^\s*(\d+)\s*x\s*(\d+)\s*$")


# --------------------------------------------------------------------------- episodes, step limit
def _max_steps_value(path: str, value, chk: Checker) -> int | str | None:
    """One value of ``max_steps``: the step limit, or :data:`NO_LIMIT` for ``"none"``; None if
    wrong (reported). Read by :func:`frozenlab.step_limit.check_step_limit`."""
    try:
        limit = check_step_limit(value, names=(path, "step_cap"))
    except ValueError as exc:
        chk.add("", str(exc))
        return None
    return NO_LIMIT if limit.max_steps is None else limit.max_steps


def step_cap_value(path: str, value, chk: Checker) -> int | None:
    """``step_cap`` (the safety cap where ``max_steps = "none"``), or None if wrong (reported)."""
    try:
        return check_step_limit(None, value, names=("max_steps", path)).step_cap
    except ValueError as exc:
        chk.add("", str(exc))
        return None


def lake_axis(path: str, value, chk: Checker, key: str = "episodes") -> tuple[list | None, bool]:
    """``episodes`` or ``max_steps`` (``key``): (the values, or None if wrong; whether it is an
    axis). A value of ``max_steps`` may also be ``"none"``, kept as :data:`NO_LIMIT` (an array
    may mix it with integers)."""
    no_limit = key == "max_steps"

    def one(p, v):
        if no_limit:
            return _max_steps_value(p, v, chk)
        return chk.integer(p, v, 1, MAX_EPISODES)

    if not isinstance(value, list):
        v = one(path, value)
        return ([v] if v is not None else None), False
    problems = grid_problems(path, value)
    if no_limit and value and not any(isinstance(v, list) for v in value):
        problems = []  # "none" mixes with integers; one() checks each value's kind
    for p, message in problems:
        chk.add(p, message)
    if problems:
        return None, True
    out = [one(key_path(path, j), v) for j, v in enumerate(value)]
    good = [v for v in out if v is not None]
    if len(good) < len(out) or not check_distinct_labels(path, [str(v) for v in good], chk):
        return None, True
    return good, True


def step_cap_of(lake: dict) -> int:
    """The safety cap of a lake's runs without a step limit."""
    return DEFAULT_STEP_CAP if lake.get("step_cap") is None else int(lake["step_cap"])


def listed_lake(lake: dict) -> dict:
    """A lake as listed in ``Study.lakes`` (an axis as a list, a single value as itself)."""
    out = {"name": lake["name"], "map": list(lake["lakemap"].rows), "source": lake["source"]}
    for key in ("episodes", "max_steps"):
        out[key] = list(lake[key]) if lake[f"{key}_grid"] else lake[key][0]
    if NO_LIMIT in lake["max_steps"]:  # only then: a lake without it is listed as before
        out["step_cap"] = step_cap_of(lake)
    if lake["random"] is not None:
        out["random"] = dict(lake["random"])
    return out


# --------------------------------------------------------------------------- lakes
def read_lakes(value, base: Path, chk: Checker, top: dict, top_cap: int | None = None):
    """One record per lake (a random item gives one per seed): name, map, episodes and
    max_steps (lists of values, with whether each is an axis), the item's hyperparameters.
    ``top`` holds the top level's ``episodes`` and ``max_steps`` as :func:`lake_axis` read them,
    ``top_cap`` its ``step_cap``."""
    if not isinstance(value, list) or not value:
        chk.add("lakes", f"expected a non-empty list of maps or tables, got {show(value)}")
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
        path = key_path("lakes", i)
        entry = {"map": item} if isinstance(item, str) else item
        if not isinstance(entry, dict):
            chk.add(path, f"expected a map name, a map file or a table, got {kind_phrase(item)} "
                    f"{show(item)}")
            continue
        chk.unknown(path, entry, LAKE_KEYS)
        map_path = path if isinstance(item, str) else key_path(path, "map")
        name_path = key_path(path, "name") if "name" in entry else map_path
        given_name = (chk.string(key_path(path, "name"), entry["name"]) if "name" in entry
                      else None)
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
        for key in ("episodes", "max_steps"):
            if key in entry:
                axes[key] = lake_axis(key_path(path, key), entry[key], chk, key)
            else:
                axes[key] = top.get(key, (None, False))
        step_cap = top_cap
        if "step_cap" in entry:
            step_cap = step_cap_value(key_path(path, "step_cap"), entry["step_cap"], chk)
            own = axes["max_steps"][0]
            if own is not None and NO_LIMIT not in own:
                chk.add(key_path(path, "step_cap"), 'applies only where max_steps = "none" (no '
                        "step limit); this lake's max_steps has no \"none\"")
        if "episodes" not in entry and "episodes" not in top:
            chk.add(key_path(path, "episodes"), "missing (give it here or at the top level)")
        hyper = None
        if "hyperparameters" in entry:
            hyper = chk.table(key_path(path, "hyperparameters"), entry["hyperparameters"])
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


def _random_lakes(spec: dict, path: str, chk: Checker):
    """``{ random = "10x10", holes = 0.25, seeds = 20 }``: (the default base name, [(seed,
    LakeMap, info)]), or (None, []) if the table is wrong."""
    chk.unknown(path, spec, RANDOM_KEYS)
    shape = None
    size = spec.get("random")
    p = key_path(path, "random")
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
                    f"side from 2 to {MAX_RANDOM_SIDE}, got {show(size)}")
            shape = None
    holes = spec.get("holes", 0.25)
    if isinstance(holes, bool) or not isinstance(holes, int | float) or not (
            math.isfinite(holes) and 0.0 <= holes < 1.0):
        chk.add(key_path(path, "holes"), f"expected a number in [0, 1), got {show(holes)}")
        holes = None
    seeds: tuple[int, ...] = ()
    if "seeds" not in spec:
        chk.add(key_path(path, "seeds"), "missing (required): a count N (seeds 0..N-1) or a "
                "list of seeds")
    else:
        seeds = chk.seeds(key_path(path, "seeds"), spec["seeds"], MAX_RANDOM_LAKES)
    if shape is None or holes is None or not seeds:
        return None, []
    drawn = []
    for seed in seeds:
        try:
            lakemap = LakeMap.random(shape, hole_fraction=holes, seed=seed)
        except MapError as exc:
            message = str(exc).removeprefix("hole_fraction: ")
            chk.add(key_path(path, "holes"), f"{message} (seed {seed})" if "draws" in message
                    else message)
            return None, []
        drawn.append((seed, lakemap, {"size": f"{shape[0]}x{shape[1]}", "holes": holes,
                                      "seed": seed}))
    return f"random{shape[0]}x{shape[1]}", drawn


def _map(spec, base: Path, path: str, chk: Checker, index: int):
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
            f"table {{ random = \"10x10\", seeds = N }}, got {kind_phrase(spec)} {show(spec)}")
    return None, default


# --------------------------------------------------------------------------- environments
def read_environments(value, chk: Checker) -> list[dict]:
    """The ``[environments]`` table: one ``{"name", "rewards", "actions", "slip"}`` per variant
    (a list of values makes one per combination, named ``name[key=value,...]``)."""
    if not isinstance(value, dict) or not value:
        chk.add("environments", f"expected a table of name = {{ rewards, actions, slip }}, got "
                f"{kind_phrase(value)} {show(value)}")
        return []
    out: list[dict] = []
    for name, variant in value.items():
        path = key_path("environments", name)
        if not isinstance(variant, dict):
            chk.add(path, f"expected a table such as {{ rewards = \"original\", actions = "
                    f"\"all\" }}, got {kind_phrase(variant)} {show(variant)}")
            continue
        chk.unknown(path, variant, ENV_KEYS)
        axes = {}
        for key, default in (("rewards", "original"), ("actions", "all"), ("slip", 0.0)):
            v = variant.get(key, default)
            grid = isinstance(v, list) and not (key == "rewards" and _is_triple(v))
            values = v if grid else [v]
            if grid and not values:
                chk.add(key_path(path, key), "expected at least one value, got an empty list")
            good = []
            for j, item in enumerate(values):
                p = key_path(key_path(path, key), j) if grid else key_path(path, key)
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
            chk.add(key_path("environments", n), "environment name produced twice by the grid")
    return out


def _is_triple(v) -> bool:
    return len(v) == 3 and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)


def _label(v) -> str:
    if isinstance(v, list):
        return "(" + ",".join(f"{x:g}" for x in v) + ")"
    return f"{v:g}" if isinstance(v, float) else str(v)


def _env_value(key, value, path, chk: Checker):
    if key == "rewards":
        try:  # a scheme's name or [goal, hole, step]; anything else is refused
            triple = resolve_rewards(value)
        except ValueError:
            chk.add(path, f"expected 'original', 'reshaped' or [goal, hole, step] finite "
                    f"numbers, got {show(value)}")
            return None
        return value if isinstance(value, str) else list(triple)
    if key == "actions":
        if value in ACTION_SETS:
            return value
        chk.add(path, f"expected 'all' or 'valid', got {show(value)}")
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and 0.0 <= value <= 1.0):
        chk.add(path, f"expected a probability in [0, 1], got {show(value)}")
        return None
    return float(value)


def lake_models(lakes: list[dict], environments: list[dict],
                chk: Checker) -> dict[tuple[int, int], bool]:
    """Whether the model of each (lake, environment) index pair is deterministic, for the pairs
    whose model builds (one per pair; it checks rewards × actions × slip × map together)."""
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
    return deterministic
