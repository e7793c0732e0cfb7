"""A study file of fitted settings: one setting per (lake, algorithm) chosen from a grid study
(by :func:`frozenlab.calibrate.calibrate`), written as a TOML study that runs exactly those
settings.

Each chosen setting is written with its *resolved* values, the ones the grid study's runs were
trained with (a linear schedule's ``"50%"`` as its number of episodes), so a run of the fitted
study is the same run, with the same run id, as the grid study's run of that setting and seed:
the fitted study grows the sweep's few seeds into many without recomputing them. The lakes,
environments, protocol (``max_steps``, ``step_cap``) and algorithms are the grid study's.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable

from ..maps import BUILTIN_NAMES, LakeMap
from .config import HYPERPARAMETERS, NO_LIMIT

__all__ = ["fitted_study_toml", "toml_value"]


def toml_value(value) -> str:
    """One TOML value: a boolean, a number (shortest round-trip form), a string, a list or an
    inline table; ``ValueError`` for anything else (None, NaN, infinity)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"cannot write {value!r} in TOML")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_key(k)} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise ValueError(f"cannot write {value!r} ({type(value).__name__}) in TOML")


def _key(name: str) -> str:
    bare = name.replace("_", "").replace("-", "").isalnum() and name.isascii()
    return name if bare else json.dumps(name)


def _lines(text: str, prefix: str = "# ") -> list[str]:
    return [prefix + line if line else prefix.rstrip() for line in text.splitlines()]


def _other_maps(lake: dict, holes: float, n: int) -> int | list[int]:
    """The seeds of ``n`` random lakes of ``lake``'s size and share of holes other than the lake
    itself (the built-in 10x10 lake is the random lake of seed 2): 0..n-1 when none of them is
    the lake (written as ``n``), else the first ``n`` seeds whose map is not."""
    rows, cols = len(lake["map"]), len(lake["map"][0])
    own = tuple(lake["map"])
    seeds: list[int] = []
    k = 0
    while len(seeds) < n:
        if tuple(LakeMap.random((rows, cols), holes, seed=k).rows) != own:
            seeds.append(k)
        k += 1
    return n if seeds == list(range(n)) else seeds


def fitted_study_toml(study: dict, choices: Iterable[dict], *, name: str = "report",
                      description: str | None = None, seeds: int | list[int] = 20,
                      header: str = "",
                      traces: str = "full", lakes: Iterable[str] | None = None,
                      random_lakes: int = 0, random_of: Iterable[str] | None = None,
                      target: str | None = None) -> str:
    """The TOML text of a study that runs, for each ``choices`` item (``lake``, ``algorithm``,
    ``setting``, and optionally ``distance``), that setting of the grid study ``study`` (its
    ``study.json`` dict, :meth:`frozenlab.study.config.Study.to_dict`), on all its
    environments, with ``seeds`` (N or a list). ``header`` becomes the file's opening comment.
    Lakes without a choice are left out; an algorithm must have a choice on every lake written.
    ``lakes`` (names) keeps only those lakes. ``random_lakes`` N > 0 adds, after each lake, N
    random lakes of its size and share of holes (:meth:`frozenlab.maps.LakeMap.random`, seeds
    0..N-1, skipping a seed whose map is the lake itself; named ``random<rows>x<cols>-<k>``, or
    ``random-<lake>-<k>`` when two lakes share a size) trained with that lake's settings: the
    same methods on other maps; ``random_of`` (names) gives random lakes only after those.
    ``target``: the study's ``target`` key (``"report"``: its report compares it with the
    ME5406 report), written when given. ``ValueError`` (one line) for a choice the study does
    not have."""
    choices = list(choices)
    if not choices:
        raise ValueError("no chosen settings to write")
    cells: dict[tuple[str, str, str], list[dict]] = {}
    for cell in study["cells"]:
        cells.setdefault((cell["lake"], cell["algorithm"], cell.get("setting", "default")),
                         []).append(cell)
    keep = None if lakes is None else list(lakes)
    for lk in keep or ():
        if not any(lake["name"] == lk for lake in study["lakes"]):
            raise ValueError(f"lake {lk!r}: not in the study (it has "
                             f"{', '.join(lake['name'] for lake in study['lakes'])})")
    if isinstance(random_lakes, bool) or not isinstance(random_lakes, int) or not \
            0 <= random_lakes <= 10_000:
        raise ValueError(f"random lakes: expected an integer from 0 to 10000, got "
                         f"{random_lakes!r}")
    random_of = None if random_of is None else list(random_of)
    for lk in random_of or ():
        if not any(lake["name"] == lk for lake in study["lakes"]) or (keep and lk not in keep):
            raise ValueError(f"random lakes of {lk!r}: not a lake written (they are "
                             f"{', '.join(keep or [lake['name'] for lake in study['lakes']])})")
    choices = [c for c in choices if keep is None or c["lake"] in keep]
    lakes = [lake for lake in study["lakes"] if any(c["lake"] == lake["name"] for c in choices)]
    algorithms = [a for a in study["algorithms"] if any(c["algorithm"] == a for c in choices)]
    chosen: dict[tuple[str, str], dict] = {}
    for c in choices:
        key = (c["lake"], c["algorithm"], c["setting"])
        if key not in cells:
            raise ValueError(f"choice {c['algorithm']} on lake {c['lake']!r}: the study has no "
                             f"setting {c['setting']!r}")
        if (c["lake"], c["algorithm"]) in chosen:
            raise ValueError(f"choice {c['algorithm']} on lake {c['lake']!r}: given twice")
        chosen[c["lake"], c["algorithm"]] = c
    for lake in lakes:
        for alg in algorithms:
            if (lake["name"], alg) not in chosen:
                raise ValueError(f"no chosen setting for {alg} on lake {lake['name']!r}")

    out = _lines(header) + ([""] if header else [])
    out.append(f"name = {toml_value(name)}")
    out.append(f"description = {toml_value(description or study.get('description') or name)}")
    out.append(f"seeds = {toml_value(list(seeds) if not isinstance(seeds, int) else seeds)}")
    out.append(f"traces = {toml_value(traces)}")
    if target is not None:
        out.append(f"target = {toml_value(target)}")
    out.append(f"algorithms = {toml_value(algorithms)}")
    sizes = [(len(lake["map"]), len(lake["map"][0])) for lake in lakes]
    written: list[tuple[str, dict, object]] = []  # (name, the lake, its map value)
    for lake, (rows, cols) in zip(lakes, sizes, strict=True):
        source = lake.get("source")
        builtin = source in BUILTIN_NAMES and list(lake["map"]) == list(
            LakeMap.builtin(source).rows)
        written.append((lake["name"], lake, source if builtin else list(lake["map"])))
        if random_lakes and (random_of is None or lake["name"] in random_of):
            holes = sum(row.count("H") for row in lake["map"]) / (rows * cols)
            base = (f"random{rows}x{cols}" if sizes.count((rows, cols)) == 1
                    else f"random-{lake['name']}")
            written.append((base, lake, {"random": f"{rows}x{cols}", "holes": round(holes, 6),
                                         "seeds": _other_maps(lake, holes, random_lakes)}))
    for item, lake, map_value in written:
        out += ["", "[[lakes]]", f"name = {toml_value(item)}", f"map = {toml_value(map_value)}"]
        episodes = lake["episodes"]
        episodes = episodes[0] if isinstance(episodes, list) else episodes
        out.append(f"episodes = {toml_value(episodes)}   # each algorithm's own below")
        max_steps = lake["max_steps"]
        if isinstance(max_steps, list):  # an axis: the chosen settings must agree on one value
            used = {cells[lake["name"], alg, chosen[lake["name"], alg]["setting"]][0]["max_steps"]
                    for alg in algorithms}
            if len(used) != 1:
                raise ValueError(f"lake {lake['name']!r}: the chosen settings differ in max_steps "
                                 f"({', '.join(sorted(map(str, used)))}), which a study gives "
                                 "per lake")
            max_steps = used.pop()
            max_steps = NO_LIMIT if max_steps is None else max_steps
        out.append(f"max_steps = {toml_value(max_steps)}")
        if "step_cap" in lake:
            out.append(f"step_cap = {toml_value(lake['step_cap'])}")
    out += ["", "[environments]"]
    for env in study["environments"]:
        fields = {k: env[k] for k in ("rewards", "actions", "slip") if k in env}
        out.append(f"{_key(env['name'])} = {toml_value(fields)}")
    for item, lake, _ in written:
        for alg in algorithms:
            c = chosen[lake["name"], alg]
            runs = cells[lake["name"], alg, c["setting"]]
            note = f"setting {c['setting']}"
            score = c.get("score", c.get("distance"))
            if score is not None:
                note += f", score {float(score):.2f}"
            elif "fallback" in c:
                note += " (no setting is compatible with the protocol: the closest regardless)"
            if item != lake["name"]:
                note += f" (the setting of lake {lake['name']})"
            out += ["", f"# {note}", f"[hyperparameters.{_key(item)}.{alg}]"]
            first = runs[0]
            out.append(f"episodes = {toml_value(first['episodes'])}")
            for key in HYPERPARAMETERS:
                if key not in first:
                    continue
                values = [json.dumps(r.get(key), sort_keys=True) for r in runs]
                if len(set(values)) != 1:
                    continue  # differs between environments (check_every): train()'s default
                out.append(f"{key} = {toml_value(first[key])}")
    return "\n".join(out) + "\n"
