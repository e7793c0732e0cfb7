"""Study files: TOML in, a validated grid of fully resolved runs out (:func:`read_study`,
:func:`parse_study`).

The file format (every key, its type and default, grids, random lakes, settings and run ids) is
documented in ``docs/studies.md``. This module reads the top level and hands each part to its
module: :mod:`.lakes` (lakes and environments), :mod:`.grid` (hyperparameters and the grid),
:mod:`.checker` (the mistakes, collected), :mod:`.ids` (run ids and setting labels) and
:mod:`.resolved` (the :class:`Study`). The names others use are importable from here."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from ..algorithms import ALGORITHMS, canonical
from ..defaults import RULE, RULES
from ..step_limit import NO_LIMIT
from ..validate import show
from .checker import Checker, StudyError, key_path, kind_phrase
from .grid import HYPERPARAMETERS, hyperparameter_tables, materialise, plan_grid
from .ids import AXES, canonical_json, parse_setting_id, run_id, setting_id, setting_label
from .lakes import (
    MAX_EPISODES,
    lake_axis,
    lake_models,
    listed_lake,
    read_environments,
    read_lakes,
    step_cap_value,
)
from .resolved import STUDY_FORMAT, TARGETS, TRACES, Study, train_kwargs

__all__ = ["Study", "StudyError", "read_study", "parse_study", "run_id", "train_kwargs",
           "canonical_json", "setting_label", "setting_id", "parse_setting_id", "HYPERPARAMETERS",
           "AXES", "TRACES", "TARGETS", "STUDY_FORMAT", "MAX_RUNS", "MAX_EPISODES", "NO_LIMIT"]

#: The most runs (cells × seeds) a study may have.
MAX_RUNS = 1_000_000
#: The most seeds of a study.
MAX_SEEDS = 1_000_000
TOP_KEYS = ("name", "description", "seeds", "algorithms", "episodes", "max_steps", "step_cap",
            "traces", "target", "defaults", "lakes", "environments", "hyperparameters")


def read_study(path, seeds: int | None = None) -> Study:
    """Read and validate the study file at ``path`` (the format: ``docs/studies.md``).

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
                source_path: str | None = None, defaults: int | None = None) -> Study:
    """Validate the TOML ``text`` of a study; map files are read relative to ``base``.
    ``defaults`` (a rule of :data:`frozenlab.defaults.RULES`) replaces the file's ``defaults``
    key: what the file would resolve to under that rule."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(source, [f"malformed TOML: {exc}"]) from None
    chk = Checker()
    study = _resolve(data, Path(base), default_name, chk, seeds, defaults)
    if chk.errors:
        raise StudyError(source, chk.errors)
    return Study(**study, source_text=text, source_path=source_path)


def _resolve(data: dict, base: Path, default_name: str, chk: Checker, seeds_override,
             rule_override=None):
    chk.unknown("", data, TOP_KEYS)
    for key in ("seeds", "algorithms", "lakes"):
        if key not in data:
            chk.add(key, "missing (required)")

    name = default_name
    if "name" in data:
        name = chk.string("name", data["name"]) or default_name
    description = data.get("description", "")
    if not isinstance(description, str):
        chk.add("description", f"expected a string, got {kind_phrase(description)}")
        description = ""
    traces = data.get("traces", TRACES[0])
    if not isinstance(traces, str) or traces not in TRACES:
        chk.add("traces", f"expected 'binned' (learning curves) or 'full' (every episode), got "
                f"{show(traces)}")
        traces = TRACES[0]
    target = data.get("target", TARGETS[-1])
    if not isinstance(target, str) or target not in TARGETS:
        chk.add("target", f"expected 'report' (compare with the ME5406 report's Tables 1-6) or "
                f"'none', got {show(target)}; a target file is given to `frozenlab report "
                "--target FILE`")
        target = TARGETS[-1]

    seeds = chk.seeds("seeds", data.get("seeds"), MAX_SEEDS) if "seeds" in data else ()
    if seeds_override is not None:
        n = chk.integer("--seeds", seeds_override, 1, MAX_SEEDS)
        seeds = tuple(range(n)) if n else seeds

    algorithms = _algorithms(data.get("algorithms"), chk) if "algorithms" in data else ()
    rule = data.get("defaults", RULE) if rule_override is None else rule_override
    if isinstance(rule, bool) or rule not in RULES:
        chk.add("defaults", f"expected {' or '.join(map(str, RULES))} (the rule that fills what "
                f"the file leaves out; {RULE}, today's, if not given; 1: the rule before, α "
                f"linear 0.5 → 0.05 and Q from 0), got {show(rule)}")
        rule = RULE

    top: dict[str, tuple[list[int] | None, bool]] = {}
    for key in ("episodes", "max_steps"):
        if key in data:
            top[key] = lake_axis(key, data[key], chk, key)
    top_cap = None
    if "step_cap" in data:
        top_cap = step_cap_value("step_cap", data["step_cap"], chk)

    lakes = read_lakes(data.get("lakes"), base, chk, top, top_cap) if "lakes" in data else []
    if "step_cap" in data and lakes and not any(
            NO_LIMIT in (lake["max_steps"] or ()) for lake in lakes):
        chk.add("step_cap", 'applies only where max_steps = "none" (no step limit), and no '
                "lake has it")
    environments = read_environments(data.get("environments", {"original": {}}), chk)

    # Hyperparameter layers: (source path, table) per (lake, algorithm), lowest first.
    hp = data.get("hyperparameters", {})
    layers_global, layers_lake = hyperparameter_tables(hp, lakes, algorithms, chk)

    # Models: one per (lake, environment); checks rewards × actions × slip × map together.
    deterministic = lake_models(lakes, environments, chk)

    if not lakes:  # still check the hyperparameters, against a stand-in lake
        for algorithm in algorithms or ("mc",):
            plan_grid(algorithm, {"lakemap": None, "episodes": [1], "max_steps": [1],
                                  "episodes_grid": False, "max_steps_grid": False,
                                  "path": "lakes[0]", "name": ""}, layers_global, {}, chk, rule)
    # With no valid algorithm (already an error) check the tables as Monte Carlo's, which
    # accepts every key, so their mistakes are reported too.
    plans = {(li, algorithm): plan_grid(algorithm, lake, layers_global, layers_lake.get(li, {}),
                                        chk, rule)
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

    out_lakes = [listed_lake(lake) for lake in lakes if lake["lakemap"] is not None]
    cells: list[dict] = []
    settings: list[dict] = []
    if not chk.errors:  # every plan is complete and the grid is within the limit
        cells, settings = materialise(lakes, environments, algorithms, plans, deterministic)
    return {"name": name, "description": description, "seeds": tuple(seeds),
            "algorithms": tuple(algorithms), "lakes": tuple(out_lakes),
            "environments": tuple(e for e in environments if e), "cells": tuple(cells),
            "settings": tuple(settings), "traces": traces, "target": target, "defaults": rule}


def _algorithms(value, chk: Checker) -> tuple[str, ...]:
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items:
        chk.add("algorithms", f"expected a non-empty list of algorithm names "
                f"({', '.join(ALGORITHMS)}), got {show(value)}")
        return ()
    out = []
    for i, name in enumerate(items):
        path = key_path("algorithms", i) if not isinstance(value, str) else "algorithms"
        try:
            algo = canonical(name)
        except ValueError:
            chk.add(path, f"unknown algorithm {show(name)}, expected one of "
                    f"{', '.join(ALGORITHMS)}")
            continue
        if algo in out:
            chk.add(path, f"algorithm {algo!r} given twice")
            continue
        out.append(algo)
    return tuple(out)
