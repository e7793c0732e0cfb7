"""The hyperparameters of a study file and its grid: the layers of hyperparameter tables (global,
per algorithm, per lake), each (lake, algorithm)'s grid of settings planned and checked as
``train()`` checks its arguments, then built into cells in grid order."""

from __future__ import annotations

import itertools
import math

from ..algorithms import ALGORITHMS, canonical
from ..defaults import RULE, default_value
from ..schedules import Schedule, has_share
from ..step_limit import NO_LIMIT
from ..validate import check_int, check_unit
from .checker import (
    Checker,
    check_distinct_labels,
    check_grid,
    grid_problems,
    key_path,
    kind_phrase,
    show,
)
from .ids import AXES, SETTING, canonical_json, setting_id, setting_label
from .lakes import lake_axis, step_cap_of

__all__ = ["HYPERPARAMETERS", "TABLE_KEYS", "MC_ONLY", "hyperparameter_tables", "plan_grid",
           "materialise"]

HYPERPARAMETERS = ("gamma", "alpha", "epsilon", "q_init", "check_every", "first_visit",
                   "learn_truncated")
#: The keys of a hyperparameter table: the hyperparameters and ``episodes`` (a training length
#: of one algorithm, or of one (lake, algorithm), in place of the lake's).
TABLE_KEYS = (*HYPERPARAMETERS, "episodes")
MC_ONLY = ("first_visit", "learn_truncated")


def hyperparameter_tables(hp, lakes, algorithms, chk: Checker):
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
        chk.add("hyperparameters", f"expected a table, got {kind_phrase(hp)}")
        hp = {}

    def section(path, table, into) -> list[str]:
        """Read ``default`` / ``<algorithm>`` subtables into ``into``; return the other keys."""
        unknown = []
        for key, sub in table.items():
            p = key_path(path, key)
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
        p = key_path("hyperparameters", key)
        if key in targets:
            sub = chk.table(p, sub)
            if sub is not None:
                for li in targets[key]:
                    for bad in section(p, sub, layers_lake.setdefault(li, {})):
                        chk.add(key_path(p, bad), f"unknown key, expected {choices}")
            continue
        for _bad in section("hyperparameters", {key: sub}, glob):
            chk.add(p, f"unknown key, expected {choices} or a lake name "
                    f"({', '.join(listed) or 'none'})")
    for li, lake in enumerate(lakes):
        if lake["hyperparameters"] is not None:
            p = key_path(lake["path"], "hyperparameters")
            for bad in section(p, lake["hyperparameters"], layers_lake.setdefault(li, {})):
                chk.add(key_path(p, bad), f"unknown key, expected {choices}")
    for algo, items in glob.items():
        layers_global[algo] = items
    return layers_global, layers_lake


def _check_values(path: str, table: dict, algo: str, chk: Checker) -> None:
    """Checks that need no lake: known keys, MC-only keys, the shape of grid arrays, the
    booleans."""
    for key, value in table.items():
        p = key_path(path, key)
        if key not in TABLE_KEYS:
            chk.add(p, f"unknown hyperparameter, expected one of {', '.join(TABLE_KEYS)}")
            continue
        if key == "episodes":
            lake_axis(p, value, chk)
            continue
        if key in MC_ONLY and algo not in ("mc", "default"):
            chk.add(p, "applies to Monte Carlo (mc) only")
        items = [(p, value)]
        if isinstance(value, list):
            if not check_grid(p, value, chk, key in ("alpha", "epsilon")):
                continue
            items = [(key_path(p, j), v) for j, v in enumerate(value)]
        if key in MC_ONLY:
            for pj, v in items:
                if not isinstance(v, bool):
                    chk.add(pj, f"expected true or false, got {show(v)}")


class _Reported(ValueError):
    """A value already reported by :func:`_check_values`."""


_DEFAULT = object()  # a hyperparameter the file leaves to train()'s default


def _resolve_value(key: str, value, episodes: int, algorithm: str, rule: int = RULE):
    """One hyperparameter value as the run config holds it, checked as train() checks it;
    ``_DEFAULT`` is the default of ``frozenlab.defaults.DEFAULTS`` for ``episodes`` under the
    study's ``rule``. Raises ValueError."""
    if value is _DEFAULT:
        value = default_value(key, episodes, rule=rule)
    if key == "gamma":
        return check_unit("gamma", value)
    if key in ("alpha", "epsilon"):
        # Every learner may take alpha = "visit_count" (1/n(s, a)), as train() does; a share
        # of the training length ("50%") is of this run's episodes.
        sched = Schedule.coerce(value, key, episodes=episodes)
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


def plan_grid(algorithm, lake, layers_global, layers_lake, chk: Checker,
              rule: int = RULE) -> dict | None:
    """The grid of (lake, algorithm), checked, without building it: ``values`` maps each key
    (episodes, max_steps, then the hyperparameters) to its list of values as written (one
    unless it is an axis; ``_DEFAULT`` for a value left to the defaults of ``rule``), ``axes``
    lists the axes in setting-id order and ``rule`` is the study's rule of defaults. Each value
    is checked as train() checks it, errors reported at the key path it came from
    (``<key>[i]`` inside an array). None if anything is wrong."""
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
                    chk.add(key_path(path, key), f"also given at {key_path(seen[key], key)}; "
                            "give it once")
                seen[key] = path
                if key == "episodes":
                    own_episodes = (key_path(path, key), value)
                else:
                    merged[key] = (key_path(path, key), value)
    ok = True
    episodes_values = lake["episodes"] or [1]  # a broken lake still gets its tables checked
    episodes_grid = lake["episodes_grid"]
    if own_episodes is not None:  # replaces the lake's (checked by _check_values)
        own, episodes_grid = lake_axis(own_episodes[0], own_episodes[1], chk)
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
        if grid and grid_problems(where, items, key in ("alpha", "epsilon")):
            ok = False  # reported by _check_values
            continue
        good = True
        for j, item in enumerate(items):
            try:
                _resolve_value(key, item, episodes_values[0], algorithm, rule)
            except _Reported:
                good = False
            except ValueError as exc:
                message = str(exc)
                prefix = f"{key}: "
                chk.add(key_path(where, j) if grid else where,
                        message[len(prefix):] if message.startswith(prefix) else message)
                good = False
        if good and grid:
            good = _check_distinct(key, where, items, episodes_values, lake, algorithm, chk)
            axes.append(key)
        ok = ok and good
        values[key] = items
    if not ok or lake["lakemap"] is None or lake["max_steps"] is None:
        return None
    return {"values": values, "axes": [key for key in AXES if key in axes], "rule": rule}


def _check_distinct(key, path, items, episodes_values, lake, algorithm, chk: Checker) -> bool:
    """No value twice in a grid array: no two labels alike, and no two schedules that resolve
    to the same schedule on the lake (for any of its episode counts, if a share is involved)."""
    labels = [setting_label(v) for v in items]
    if not check_distinct_labels(path, labels, chk):
        return False
    if key not in ("alpha", "epsilon"):
        return True  # numbers and booleans: equal values have equal labels
    share = any(has_share(v) for v in items)  # then equality depends on the lake's episodes
    for episodes in episodes_values if share else episodes_values[:1]:
        seen: dict[str, int] = {}
        for j, item in enumerate(items):
            resolved = _resolve_value(key, item, episodes, algorithm)
            text = canonical_json(resolved)
            if text in seen:
                on = f" on lake {lake['name']!r} with {episodes} episodes" if share else ""
                chk.add(key_path(path, j), f"the same schedule as [{seen[text]}]{on} "
                        f"({Schedule.coerce(resolved, key)}); each value of a grid must differ")
                return False
            seen[text] = j
    return True


def materialise(lakes, environments, algorithms, plans, deterministic):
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
                    if cell["check_every"] is None and det:  # train()'s own default
                        cell["check_every"] = 1  # (slippery: null, the checks' budget)
                    if cell["max_steps"] is None:  # no step limit: the cap is part of the run
                        cell["step_cap"] = step_cap_of(lake)
                    cells.append(cell)
    return cells, settings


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
                resolved[memo] = _resolve_value(key, items[j], episodes, algorithm,
                                                plan["rule"])
            hyper[key] = resolved[memo]
        point_labels = {key: labels[key][pick[key]] for key in axes}
        points.append((setting_id(point_labels), {key: values[key][pick[key]] for key in axes},
                       point_labels, hyper))
    return points
