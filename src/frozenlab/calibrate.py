"""Calibration: for each (lake, algorithm) of a grid study, the setting whose results come
closest to a target's table rows (by default the report's Tables 1-6).

The report tuned each algorithm once and kept that setting in its three environments, so a
setting here is one grid point of a (lake, algorithm), shared by every environment: its distance
is the sum over the environments of that lake present both in the study and in the target.

The target (its schema, reading and validation) is :mod:`frozenlab.calibration_target`'s; a
finished study directory is read by :func:`frozenlab.study_dir.load_finished_results`. Their
names are importable from here.

Our side of a row (one lake, environment, algorithm and setting, over its seeds)
==============================================================================

- ``ratio_reaching``, ``ratio_falling``: the mean over seeds;
- ``episodes_to_correct`` (the report's episode number) and ``final_path_length`` (its episode
  length): the median over the seeds that have one (found a correct policy; whose final greedy
  policy reaches the goal), and null (never) when fewer than half the seeds have one.

Distance (in points)
====================

Per environment, the sum of four terms; a setting's distance is the sum over environments:

- each ratio: ``100 · |ours − target|``, percentage points;
- episode number: ``POINTS_PER_DECADE · |log10(ours) − log10(target)|``, 25 points per factor
  of 10 (a factor of 2 is 7.5 points);
- episode length: ``POINTS_PER_MOVE · |ours − target|``, 1 point per move;
- for the last two, ``NULL_PENALTY`` (50 points) when exactly one side is null, 0 when both are.

The setting with the smallest distance is chosen (ties: the first in grid order).

Intervals and "inside"
======================

For every target number we give our mean and 95% interval, a seeded percentile bootstrap over
seeds (:func:`frozenlab.metrics.bootstrap_ci`): the ratios over all seeds, the episode number
and length over the seeds that have one (the mean of those, beside the median used by the
distance). The target is *inside* when ``low <= target <= high``; a finite target is never
inside when no seed has a value. A null target (never) is inside when 0 lies in the bootstrap
interval of the share of seeds that have a value (so when none, or few enough, do).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NoReturn

import numpy as np

from .calibration_target import (
    COLUMNS,
    TARGET_COLUMNS,
    Row,
    Target,
    TargetError,
    parse_target,
    read_target,
    shipped_target,
)
from .metrics import bootstrap_ci, within_interval
from .study_dir import load_finished_results

__all__ = [
    "POINTS_PER_DECADE",
    "POINTS_PER_MOVE",
    "NULL_PENALTY",
    "DISTANCE",
    "Choice",
    "Calibration",
    "point_values",
    "aggregate_row",
    "cell_distance",
    "inside",
    "calibrate",
    # the target (frozenlab.calibration_target)
    "COLUMNS",
    "TARGET_COLUMNS",
    "TargetError",
    "Target",
    "shipped_target",
    "read_target",
    "parse_target",
    # a finished study directory (frozenlab.study_dir)
    "load_finished_results",
]

LABELS = {"ratio_reaching": "ratio of reaching", "ratio_falling": "ratio of falling",
          "episodes_to_correct": "episode number", "final_path_length": "episode length"}

POINTS_PER_DECADE = 25.0
POINTS_PER_MOVE = 1.0
NULL_PENALTY = 50.0

#: The distance's definition, as printed and as ``--json``'s ``"distance"``.
DISTANCE: dict[str, Any] = {
    "definition": (
        "sum over the environments of the lake in both study and target of: 100·|Δ ratio of "
        f"reaching| + 100·|Δ ratio of falling| (percentage points) + {POINTS_PER_DECADE:g}·"
        "|Δ log10 episode number| + "
        f"{POINTS_PER_MOVE:g}·|Δ episode length| (moves); {NULL_PENALTY:g} points for an "
        "episode number or length null (never) on one side only, 0 when null on both; ours: "
        "mean ratios over seeds, median episode number and length over the seeds that have one, "
        "null when fewer than half do"),
    "ratio_points": 100.0,
    "points_per_decade": POINTS_PER_DECADE,
    "points_per_move": POINTS_PER_MOVE,
    "null_penalty": NULL_PENALTY,
    "null_when_fewer_than": "half the seeds",
}


# --------------------------------------------------------------------------- our side
def _finite(values) -> np.ndarray:
    x = np.asarray(values, dtype=float)
    return x[np.isfinite(x)]


def _none(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def point_values(rows) -> dict[str, float | None]:
    """What the distance uses of one (lake, environment, algorithm, setting), ``rows`` a
    DataFrame with a row a seed: the mean ratios; the median episode number and length over the
    seeds that have one, None (never) when fewer than half do."""
    out: dict[str, float | None] = {}
    for key in COLUMNS:
        values = np.asarray(rows[key], dtype=float)
        finite = _finite(values)
        if key.startswith("ratio"):
            out[key] = float(finite.mean()) if finite.size else None
        else:
            out[key] = float(np.median(finite)) if values.size and 2 * finite.size >= \
                values.size else None
    return out


def aggregate_row(rows) -> dict[str, dict[str, Any]]:
    """Our side of one (lake, environment, algorithm, setting): for each of :data:`COLUMNS`,
    ``value`` (what the distance uses: mean ratio; median episode number / length over the seeds
    that have one, None when fewer than half do), ``mean``, ``low``, ``high`` (bootstrap 95%
    interval of the mean, over the seeds that have a value), ``n`` (seeds with a value), ``of``
    (seeds), and for the episode columns ``share_low``, ``share_high`` (the bootstrap interval of
    the share of seeds with a value). ``rows``: a DataFrame with the four columns, a row a seed."""
    out: dict[str, dict[str, Any]] = {}
    point = point_values(rows)
    for key in COLUMNS:
        values = np.asarray(rows[key], dtype=float)
        n, of = int(np.isfinite(values).sum()), int(values.size)
        mean, low, high = bootstrap_ci(values)
        entry: dict[str, Any] = {"value": point[key], "mean": _none(mean), "low": _none(low),
                                 "high": _none(high), "n": n, "of": of}
        if not key.startswith("ratio"):
            _, s_low, s_high = bootstrap_ci(np.isfinite(values).astype(float))
            entry["share_low"], entry["share_high"] = _none(s_low), _none(s_high)
        out[key] = entry
    return out


def cell_distance(target: Row, ours: dict[str, float | None]) -> tuple[float, dict[str, float]]:
    """The distance of one environment's row (see the module docstring) and its four terms;
    ``ours`` maps each of :data:`COLUMNS` to our value (None: never)."""
    terms: dict[str, float] = {}
    for key in COLUMNS:
        t, o = target[key], ours[key]
        if t is None or o is None:  # (a ratio is never None in a valid target or a study)
            terms[key] = 0.0 if t is None and o is None else NULL_PENALTY
        elif key.startswith("ratio"):
            terms[key] = 100.0 * abs(o - t)
        elif key == "episodes_to_correct":
            terms[key] = POINTS_PER_DECADE * abs(math.log10(o) - math.log10(t))
        else:
            terms[key] = POINTS_PER_MOVE * abs(o - t)
    return float(sum(terms.values())), terms


def inside(target: float | None, entry: dict[str, Any]) -> bool:
    """Whether a target number lies inside our 95% interval (``entry`` from
    :func:`aggregate_row`); for a null target, whether 0 lies in the interval of the share of
    seeds that have a value. The rule is :func:`frozenlab.metrics.within_interval`'s."""
    return within_interval(target, entry["low"], entry["high"],
                           share_low=entry.get("share_low"), count=entry["n"])


# --------------------------------------------------------------------------- the choice
@dataclass
class Choice:
    """The chosen setting of one (lake, algorithm), with the ranking of every setting."""

    lake: str
    algorithm: str
    setting: str
    distance: float
    ranking: list[tuple[str, float]]
    cells: list[dict[str, Any]]
    unused_environments: list[str] = field(default_factory=list)

    @property
    def runner_up(self) -> tuple[str, float] | None:
        return self.ranking[1] if len(self.ranking) > 1 else None

    def to_dict(self) -> dict[str, Any]:
        ru = self.runner_up
        return {"lake": self.lake, "algorithm": self.algorithm, "setting": self.setting,
                "distance": self.distance,
                "runner_up": None if ru is None else {"setting": ru[0], "distance": ru[1]},
                "settings": len(self.ranking),
                "ranking": [{"setting": s, "distance": d} for s, d in self.ranking],
                "cells": self.cells,
                "unused_target_environments": self.unused_environments}


@dataclass
class Calibration:
    choices: list[Choice]
    target: dict[str, Any]
    skipped: list[dict[str, str]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"choices": [c.to_dict() for c in self.choices], "target": self.target,
                "distance": DISTANCE, "skipped": self.skipped}

    def lines(self) -> list[str]:
        return _text(self)


def _ordered(values) -> list:
    return list(dict.fromkeys(values))


def calibrate(results, target: Target) -> Calibration:
    """Choose, for each (lake, algorithm) of the target that the study has, the setting of
    ``results`` (one row per run, as :func:`frozenlab.study.store.load_results` gives) closest to
    the target (see the module docstring). Raises :class:`TargetError` when a target file names
    an algorithm or lake the study lacks, or a (lake, algorithm) shares no environment with the
    study."""
    missing = [c for c in ("lake", "environment", "algorithm", "setting", "seed", *COLUMNS)
               if c not in results.columns]
    if missing:
        raise ValueError(f"results lack the column(s) {', '.join(missing)}")
    if len(results) == 0:
        raise ValueError("no finished runs to calibrate")
    lakes = _ordered(results["lake"])
    algorithms = _ordered(results["algorithm"])
    where = target.where

    def fail(message: str) -> NoReturn:
        raise TargetError(f"{where}: {message}")

    todo: list[tuple[str, str]] = []
    skipped: list[dict[str, str]] = []
    for alg, by_lake in target.tables.items():
        if alg not in algorithms:
            if target.strict:
                fail(f"tables.{alg}: algorithm {alg!r} is not in the study (it has "
                     f"{', '.join(algorithms)})")
            skipped.extend({"lake": lk, "algorithm": alg, "why": "algorithm not in the study"}
                           for lk in by_lake)
            continue
        for lake in by_lake:
            if lake not in lakes:
                if target.strict:
                    fail(f"tables.{alg}.{lake}: lake {lake!r} is not in the study (it has "
                         f"{', '.join(lakes)})")
                skipped.append({"lake": lake, "algorithm": alg, "why": "lake not in the study"})
                continue
            todo.append((lake, alg))
    if not todo:
        fail(f"none of its (lake, algorithm) pairs is in the study (it has lakes "
             f"{', '.join(lakes)} and algorithms {', '.join(algorithms)})")
    todo.sort(key=lambda p: (lakes.index(p[0]), algorithms.index(p[1])))

    choices = []
    for lake, alg in todo:
        part = results[(results["lake"] == lake) & (results["algorithm"] == alg)]
        if len(part) == 0:
            fail(f"tables.{alg}.{lake}: the study has no {alg} runs on lake {lake!r}")
        rows = target.tables[alg][lake]
        study_envs = _ordered(part["environment"])
        envs = [e for e in study_envs if e in rows]
        if not envs:
            fail(f"tables.{alg}.{lake}: none of its environments ({', '.join(rows)}) is in the "
                 f"study (it has {', '.join(study_envs)})")
        choices.append(_choose(part, lake, alg, envs, rows,
                               [e for e in rows if e not in study_envs]))
    return Calibration(choices, target.source, skipped)


def _choose(part, lake: str, alg: str, envs: list[str], rows: dict[str, Row],
            unused: list[str]) -> Choice:
    # The distance needs only the point values; the bootstrap intervals are computed for the
    # chosen setting alone, so a grid of thousands of settings ranks in a second.
    part = part[part["environment"].isin(envs)]
    groups = {key: g for key, g in part.groupby(["setting", "environment"], sort=False)}
    scored = []
    for order, setting in enumerate(_ordered(part["setting"])):
        if any((setting, env) not in groups for env in envs):
            continue  # a setting lacking one of the environments is not comparable
        total = sum(cell_distance(rows[env], point_values(groups[setting, env]))[0]
                    for env in envs)
        scored.append((total, order, setting))
    if not scored:
        raise ValueError(f"{alg} on lake {lake!r}: no setting has runs in every environment "
                         f"({', '.join(envs)})")
    scored.sort(key=lambda s: (s[0], s[1]))
    _, _, best = scored[0]
    cells = []
    for env in envs:
        ours = aggregate_row(groups[best, env])
        d, terms = cell_distance(rows[env], {k: ours[k]["value"] for k in COLUMNS})
        cells.append({"environment": env, "target": dict(rows[env]), "ours": ours,
                      "inside": {k: inside(rows[env][k], ours[k]) for k in COLUMNS},
                      "distance": d, "terms": terms})
    return Choice(lake, alg, str(best), float(sum(c["distance"] for c in cells)),
                  [(str(s), float(t)) for t, _, s in scored], cells, unused)


# --------------------------------------------------------------------------- text
def _fmt(key: str, x: float | None, exact: bool = False) -> str:
    if x is None:
        return "never"
    if key.startswith("ratio"):
        return f"{round(100 * x, 4):g}%" if exact else f"{100 * x:.1f}%"
    if exact:
        return f"{x:g}"
    return f"{x:.0f}" if key == "episodes_to_correct" else f"{x:g}"


def _ours(key: str, e: dict[str, Any]) -> str:
    if e["mean"] is None:
        text = "never"
    elif e["low"] == e["high"]:
        text = _fmt(key, e["mean"])
    else:
        text = f"{_fmt(key, e['mean'])} [{_fmt(key, e['low'])}, {_fmt(key, e['high'])}]"
    if not key.startswith("ratio"):
        text += f" ({e['n']}/{e['of']} seeds"
        text += f", median {_fmt(key, e['value'])})" if e["value"] is not None else ")"
    return text


def _text(cal: Calibration) -> list[str]:
    src = cal.target
    name = src.get("shipped") or src.get("file")
    lines = [f"target: {name}" + (f" ({src['source']})" if src.get("source") else ""),
             f"distance: {DISTANCE['definition']}"]
    for s in cal.skipped:
        lines.append(f"skipped: {s['algorithm']} on {s['lake']} ({s['why']})")
    inside_n = total_n = 0
    for c in cal.choices:
        ru = c.runner_up
        runner = f"; runner-up {ru[0]} at {ru[1]:.1f}" if ru else ""
        lines.append("")
        lines.append(f"{c.lake} {c.algorithm}: {c.setting}  distance {c.distance:.1f} over "
                     f"{len(c.cells)} environment{'s' if len(c.cells) != 1 else ''} "
                     f"({len(c.ranking)} setting{'s' if len(c.ranking) != 1 else ''}{runner})")
        if c.unused_environments:
            lines.append(f"  not in the study: {', '.join(c.unused_environments)}")
        for cell in c.cells:
            lines.append(f"  {cell['environment']} (distance {cell['distance']:.1f})")
            for key in COLUMNS:
                ok = cell["inside"][key]
                inside_n += ok
                total_n += 1
                goal = _fmt(key, cell["target"][key], exact=True)
                lines.append(f"    {LABELS[key]:<18} target {goal:>7}"
                             f"  ours {_ours(key, cell['ours'][key])}"
                             f"  {'inside' if ok else 'outside'}")
    lines.append("")
    lines.append(f"{inside_n} of {total_n} target numbers inside our 95% intervals "
                 "(at the chosen settings)")
    return lines
