"""Calibration: for each (lake, algorithm) of a grid study, the setting whose single runs look
most like a target's table rows (by default the report's Tables 1-6), among the settings
compatible with the target's protocol.

The report tuned each algorithm once and kept that setting in its three environments, so a
setting here is one grid point of a (lake, algorithm), shared by every environment of that lake
present both in the study and in the target.

The target (its schema, reading and validation) is :mod:`frozenlab.calibration_target`'s; a
finished study directory is read by :func:`frozenlab.study_dir.load_finished_results`; the
checks of the fit (identification, leaving one environment out, the random-setting baseline)
are :mod:`frozenlab.calibration_checks`', the protocol's (cut episodes at a longer cap) are
:mod:`frozenlab.calibration_protocol`'s. Their names are importable from here.

What is compared
================

The report's numbers are single runs, so each is placed among our *single runs* (seeds) of the
setting, never against a mean:

- ratio of reaching: our per-seed ``ratio_reaching``;
- ratio of falling: our per-seed ``ratio_falling + ratio_cut``: the report's episodes end only
  at the goal or in a hole, so its falling is everything that did not reach; ours may be cut
  by the safety cap, and a cut episode did not reach either;
- episode number: our per-seed ``episodes_to_plateau``, the report's own reading (of its
  training plots: the onset of the plateau of reaching;
  :func:`frozenlab.metrics.episodes_to_plateau`), never where a seed has none;
- episode length: our per-seed ``final_path_length``, never where the final greedy policy
  does not reach the goal.

Score (one unit)
================

Each target number scores :func:`frozenlab.metrics.runs_score` against our seeds: ``|2p - 1|``
for its mid-rank percentile ``p`` among them, from 0 (at our median) to 1 (beyond every seed);
a "never" ranks above every number, so the report's never scores the share of our seeds that
found one. A setting's score is the sum over the environments of its reaching, episode number
and episode length: reaching and falling are counted once, as they are complementary on both
sides. The setting with the smallest score among the compatible ones is chosen (ties: the first
in grid order).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NoReturn

import numpy as np

from .calibration_target import (
    COLUMNS,
    EPISODE_NUMBER,
    TARGET_COLUMNS,
    Row,
    Target,
    TargetError,
    parse_target,
    read_target,
    shipped_target,
)
from .metrics import bootstrap_ci, runs_scores, within_interval, within_runs
from .study_dir import load_finished_results

__all__ = [
    "FIT_COLUMNS",
    "VALUE_KEYS",
    "SCORE",
    "Grid",
    "Choice",
    "Calibration",
    "our_values",
    "build_grids",
    "setting_scores",
    "aggregate_row",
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

LABELS = {"ratio_reaching": "ratio of reaching", "ratio_falling": "ratio of falling (+ cut)",
          EPISODE_NUMBER: "episode number", "final_path_length": "episode length"}

#: The target numbers the score sums (per environment); falling is reaching's complement.
FIT_COLUMNS = ("ratio_reaching", EPISODE_NUMBER, "final_path_length")

#: What a grid keeps per setting, environment and seed: the target's columns and the cut share.
VALUE_KEYS = (*COLUMNS, "ratio_cut")

#: The score's definition, as printed and as ``--json``'s ``"score"``.
SCORE: dict[str, Any] = {
    "definition": (
        "sum over the environments of the lake in both study and target of runs_score(target, "
        "our seeds) for the ratio of reaching, the episode number (our episodes_to_plateau) and "
        "the episode length (our final_path_length): |2p - 1| for the target's mid-rank "
        "percentile p among our single runs, 0 at their median, 1 beyond them all; never ranks "
        "above every number. Falling (ours: falling + cut) is reaching's complement and is not "
        "counted again"),
    "columns": list(FIT_COLUMNS),
    "per_number": "frozenlab.metrics.runs_score",
    "ties": "the first setting in grid order",
}


# --------------------------------------------------------------------------- our side
def our_values(rows, key: str) -> np.ndarray:
    """Our per-seed values of ``key`` (one of :data:`VALUE_KEYS`: what a target's number is
    compared with, and the cut share) for the runs ``rows`` (a DataFrame, a row a seed): NaN
    where a seed has none (never). ``ratio_falling`` is falling + cut (see the module
    docstring); ``ratio_cut`` is 0 for results without a cut column."""
    import pandas as pd

    def column(name: str) -> np.ndarray:
        if name not in rows.columns:
            raise ValueError(f"results lack the column {name} (a study made by an older "
                             "frozenlab: run it again to calibrate on it)")
        return pd.to_numeric(rows[name], errors="coerce").to_numpy(dtype=float)

    if key == "ratio_cut":
        return _cut(rows)
    if key == "ratio_falling":  # results without a cut column cut nothing
        return column("ratio_falling") + _cut(rows)
    return column(key)


@dataclass
class Grid:
    """The settings of one (lake, algorithm) as arrays: ``values[key]`` has shape (settings,
    environments, seeds), our per-seed values of each of :data:`COLUMNS` (and ``ratio_cut``),
    NaN for never; ``targets[e]`` is the target's row of ``environments[e]``; ``compatible``
    marks the settings that the fit may choose (all, until a protocol check says otherwise)."""

    lake: str
    algorithm: str
    settings: list[str]
    environments: list[str]
    seeds: list[int]
    values: dict[str, np.ndarray]
    targets: list[Row]
    shortest: int | None
    unused_environments: list[str] = field(default_factory=list)
    compatible: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    incomplete: int = 0   # settings left out: some environment or seed missing

    def __post_init__(self):
        if self.compatible.size != len(self.settings):
            self.compatible = np.ones(len(self.settings), dtype=bool)

    def informative(self, e: int, key: str) -> bool:
        """Whether target number ``key`` of environment ``e`` says something: every number but
        an episode length equal to the lake's shortest path, which any converged policy gives
        (a target's never is informative)."""
        return not (key == "final_path_length" and self.targets[e][key] is not None
                    and self.shortest is not None and self.targets[e][key] == self.shortest)


def _cut(rows) -> np.ndarray:
    """The per-seed cut share of ``rows`` (0 where the results have no cut column)."""
    import pandas as pd

    name = next((c for c in ("ratio_cut", "ratio_timeout") if c in rows.columns), None)
    if name is None:
        return np.zeros(len(rows))
    return np.nan_to_num(pd.to_numeric(rows[name], errors="coerce").to_numpy(dtype=float))


def _ordered(values) -> list:
    return list(dict.fromkeys(values))


def _grid(part, lake: str, alg: str, envs: list[str], rows: dict[str, Row],
          unused: list[str]) -> Grid:
    import pandas as pd

    part = part[part["environment"].isin(envs)]
    seeds = sorted(int(s) for s in _ordered(part["seed"]))
    settings, arrays, incomplete = [], [], 0
    keys = VALUE_KEYS
    groups = {k: g for k, g in part.groupby(["setting", "environment"], sort=False)}
    for setting in _ordered(part["setting"]):
        block = np.full((len(keys), len(envs), len(seeds)), math.nan)
        complete = True
        for e, env in enumerate(envs):
            g = groups.get((setting, env))
            if g is None or sorted(int(s) for s in g["seed"]) != seeds:
                complete = False
                break
            g = g.sort_values("seed")
            for k, key in enumerate(keys):
                block[k, e] = our_values(g, key)
        if not complete:
            incomplete += 1
            continue
        settings.append(str(setting))
        arrays.append(block)
    if not settings:
        raise ValueError(f"{alg} on lake {lake!r}: no setting has runs of the same seeds in every "
                         f"environment ({', '.join(envs)})")
    stacked = np.stack(arrays)  # (S, keys, E, n)
    values = {key: stacked[:, k] for k, key in enumerate(keys)}
    shortest = None
    if "shortest_path_length" in part.columns:
        lengths = pd.to_numeric(part["shortest_path_length"], errors="coerce").dropna()
        shortest = int(lengths.iloc[0]) if len(lengths) else None
    return Grid(lake, alg, settings, envs, seeds, values, [rows[e] for e in envs], shortest,
                unused, incomplete=incomplete)


def build_grids(results, target: Target) -> tuple[list[Grid], list[dict[str, str]]]:
    """One :class:`Grid` for each (lake, algorithm) of the target that the study has, in the
    study's order, and the target's pairs skipped (not in the study; a shipped target only).
    Raises :class:`TargetError` when a target file names an algorithm or lake the study lacks,
    or a (lake, algorithm) shares no environment with the study."""
    missing = [c for c in ("lake", "environment", "algorithm", "setting", "seed", "ratio_reaching",
                           "ratio_falling") if c not in results.columns]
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
    grids = []
    for lake, alg in todo:
        part = results[(results["lake"] == lake) & (results["algorithm"] == alg)]
        rows = target.tables[alg][lake]
        study_envs = _ordered(part["environment"])
        envs = [e for e in study_envs if e in rows]
        if not envs:
            fail(f"tables.{alg}.{lake}: none of its environments ({', '.join(rows)}) is in the "
                 f"study (it has {', '.join(study_envs)})")
        grids.append(_grid(part, lake, alg, envs, rows,
                           [e for e in rows if e not in study_envs]))
    return grids, skipped


# --------------------------------------------------------------------------- the score
def number_scores(grid: Grid, e: int, key: str, idx: np.ndarray | None = None) -> np.ndarray:
    """:func:`frozenlab.metrics.runs_scores` of target number ``key`` of environment ``e``
    against each setting's seeds: shape (settings,), or (settings, resamples) with ``idx``
    (resamples × seeds: the seeds' indices each resample draws)."""
    x = grid.values[key][:, e, :]
    if idx is not None:
        x = x[:, idx]
    return runs_scores(grid.targets[e][key], x)


def setting_scores(grid: Grid, idx: np.ndarray | None = None,
                   environments: list[int] | None = None) -> np.ndarray:
    """Each setting's score (module docstring) over ``environments`` (indices; default all):
    shape (settings,), or (settings, resamples) with ``idx``."""
    envs = range(len(grid.environments)) if environments is None else environments
    total = 0.0
    for e in envs:
        for key in FIT_COLUMNS:
            total = total + number_scores(grid, e, key, idx)
    return np.asarray(total, dtype=float)


# --------------------------------------------------------------------------- the rows shown
def _none(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def aggregate_row(grid: Grid, s: int, e: int) -> dict[str, dict[str, Any]]:
    """Our side of setting ``s`` in environment ``e``, for each of :data:`COLUMNS`: ``mean``,
    ``low``, ``high`` (bootstrap 95% interval of the mean over the seeds that have a value),
    ``median``, ``n`` (seeds with a value), ``of`` (seeds), ``runs`` (the per-seed values, None
    for never), ``score`` (:func:`frozenlab.metrics.runs_score` of the target number) and
    ``within_runs`` (:func:`frozenlab.metrics.within_runs`); the episode columns also
    ``share_low``/``share_high``, the interval of the share of seeds with a value."""
    out: dict[str, dict[str, Any]] = {}
    for key in COLUMNS:
        values = grid.values[key][s, e]
        finite = values[np.isfinite(values)]
        mean, low, high = bootstrap_ci(values)
        target = grid.targets[e][key]
        entry: dict[str, Any] = {
            "mean": _none(mean), "low": _none(low), "high": _none(high),
            "median": float(np.median(finite)) if finite.size else None,
            "n": int(finite.size), "of": int(values.size),
            "runs": [_none(v) for v in values],
            "score": float(runs_scores(target, values)),
            "within_runs": within_runs(target, values)}
        if not key.startswith("ratio"):
            _, s_low, s_high = bootstrap_ci(np.isfinite(values).astype(float))
            entry["share_low"], entry["share_high"] = _none(s_low), _none(s_high)
        out[key] = entry
    return out


def inside(target: float | None, entry: dict[str, Any]) -> bool:
    """Whether a target number lies inside our 95% interval (``entry`` from
    :func:`aggregate_row`); for a null target, whether 0 lies in the interval of the share of
    seeds that have a value. The rule is :func:`frozenlab.metrics.within_interval`'s."""
    return within_interval(target, entry["low"], entry["high"],
                           share_low=entry.get("share_low"), count=entry["n"])


# --------------------------------------------------------------------------- the choice
@dataclass
class Choice:
    """The chosen setting of one (lake, algorithm) (None when no setting is compatible with the
    protocol), with the ranking of the compatible settings."""

    lake: str
    algorithm: str
    setting: str | None
    score: float | None
    ranking: list[tuple[str, float]]
    cells: list[dict[str, Any]]
    unused_environments: list[str] = field(default_factory=list)
    settings: int = 0
    compatible: int = 0
    checks: dict[str, Any] = field(default_factory=dict)

    @property
    def distance(self) -> float | None:
        """The score, under the name study files and older readers use."""
        return self.score

    @property
    def runner_up(self) -> tuple[str, float] | None:
        return self.ranking[1] if len(self.ranking) > 1 else None

    def to_dict(self) -> dict[str, Any]:
        ru = self.runner_up
        return {"lake": self.lake, "algorithm": self.algorithm, "setting": self.setting,
                "score": self.score, "distance": self.score,
                "runner_up": None if ru is None else {"setting": ru[0], "score": ru[1]},
                "margin": None if ru is None or self.score is None else ru[1] - self.score,
                "settings": self.settings, "compatible_settings": self.compatible,
                "ranking": [{"setting": s, "score": d} for s, d in self.ranking],
                "cells": self.cells, "unused_target_environments": self.unused_environments,
                **self.checks}


def choose(grid: Grid) -> Choice:
    """The :class:`Choice` of one grid: its best compatible setting and the rows shown."""
    scores = setting_scores(grid)
    order = sorted((i for i in range(len(grid.settings)) if grid.compatible[i]),
                   key=lambda i: (scores[i], i))
    ranking = [(grid.settings[i], float(scores[i])) for i in order]
    n_compat = int(grid.compatible.sum())
    if not order:  # none compatible: say which setting would have been closest regardless
        best = int(np.argmin(scores))
        return Choice(grid.lake, grid.algorithm, None, None, [], [], grid.unused_environments,
                      len(grid.settings), 0, {"fallback": grid.settings[best],
                                              "fallback_score": float(scores[best])})
    best = order[0]
    cells = []
    for e, env in enumerate(grid.environments):
        ours = aggregate_row(grid, best, e)
        target = grid.targets[e]
        cells.append({"environment": env, "target": dict(target), "ours": ours,
                      "inside": {k: inside(target[k], ours[k]) for k in COLUMNS},
                      "score": float(sum(ours[k]["score"] for k in FIT_COLUMNS))})
    return Choice(grid.lake, grid.algorithm, grid.settings[best], float(scores[best]), ranking,
                  cells, grid.unused_environments, len(grid.settings), n_compat)


@dataclass
class Calibration:
    choices: list[Choice]
    target: dict[str, Any]
    skipped: list[dict[str, str]] = field(default_factory=list)
    grids: list[Grid] = field(default_factory=list, repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {"choices": [c.to_dict() for c in self.choices], "target": self.target,
                "score": SCORE, "skipped": self.skipped}

    def lines(self) -> list[str]:
        return _text(self)


def calibrate(results, target: Target, grids: list[Grid] | None = None) -> Calibration:
    """Choose, for each (lake, algorithm) of the target that the study has, the setting of
    ``results`` (one row per run, as :func:`frozenlab.study.store.load_results` gives) whose
    single runs score closest to the target (module docstring), among each grid's compatible
    settings (``grids`` from :func:`build_grids`, their ``compatible`` marks set by a protocol
    check; default: every setting). Raises :class:`TargetError` when a target file names an
    algorithm or lake the study lacks, or a (lake, algorithm) shares no environment with the
    study."""
    skipped: list[dict[str, str]] = []
    if grids is None:
        grids, skipped = build_grids(results, target)
    return Calibration([choose(g) for g in grids], target.source, skipped, grids)


# --------------------------------------------------------------------------- text
def _fmt(key: str, x: float | None, exact: bool = False) -> str:
    if x is None:
        return "never"
    if key.startswith("ratio"):
        return f"{round(100 * x, 4):g}%" if exact else f"{100 * x:.1f}%"
    if exact:
        return f"{x:g}"
    return f"{x:.0f}" if key == EPISODE_NUMBER else f"{x:g}"


def _ours(key: str, e: dict[str, Any]) -> str:
    runs = ", ".join(_fmt(key, v) for v in e["runs"])
    return f"runs {runs}"


def _text(cal: Calibration) -> list[str]:
    src = cal.target
    name = src.get("shipped") or src.get("file")
    lines = [f"target: {name}" + (f" ({src['source']})" if src.get("source") else ""),
             f"score: {SCORE['definition']}"]
    for s in cal.skipped:
        lines.append(f"skipped: {s['algorithm']} on {s['lake']} ({s['why']})")
    within_n = total_n = 0
    for c in cal.choices:
        lines.append("")
        if c.setting is None:
            lines.append(f"{c.lake} {c.algorithm}: no setting compatible with the protocol (of "
                         f"{c.settings})")
            continue
        ru = c.runner_up
        runner = f"; runner-up {ru[0]} at {ru[1]:.2f}" if ru else ""
        lines.append(f"{c.lake} {c.algorithm}: {c.setting}  score {c.score:.2f} over "
                     f"{len(c.cells)} environment{'s' if len(c.cells) != 1 else ''} "
                     f"({c.compatible} compatible of {c.settings} settings{runner})")
        if c.unused_environments:
            lines.append(f"  not in the study: {', '.join(c.unused_environments)}")
        for cell in c.cells:
            lines.append(f"  {cell['environment']} (score {cell['score']:.2f})")
            for key in COLUMNS:
                ok = cell["ours"][key]["within_runs"]
                within_n += ok
                total_n += 1
                goal = _fmt(key, cell["target"][key], exact=True)
                lines.append(f"    {LABELS[key]:<24} target {goal:>7}  ours "
                             f"{_ours(key, cell['ours'][key])}  "
                             f"{'within' if ok else 'outside'}")
    lines.append("")
    lines.append(f"{within_n} of {total_n} target numbers within the middle 95% of the chosen "
                 "settings' single runs (the runs that chose them: not a result)")
    return lines
