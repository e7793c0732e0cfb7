"""Sensitivity to the hyperparameters: what a grid study's figures show, as drawing jobs.

A grid study (``study/config.py``, "Grids") runs each (lake, algorithm) at several *settings*;
each run's ``setting`` is an id such as ``episodes=3000,epsilon=linear:1:0.01:50%,alpha=0.1``
(``"default"`` without a grid). :func:`plan` turns the results (one row per run) into jobs for
:func:`frozenlab.report.figures.render_job`, two figures per (lake, environment):

``sensitivity_<lake>_<environment>.png`` (kind ``"sensitivity"``), in the style of Sutton &
Barto's Figure 6.3: performance against one axis, two rows of panels, the mean over seeds of the
ratio of reaching and the share of seeds whose final greedy policy is correct, each point with
its 95% percentile-bootstrap interval over seeds (:func:`frozenlab.metrics.bootstrap_ci`, drawn
as a band; computed on the drawing worker).

- **x** is ``alpha`` when α varies for any algorithm there; else the first varying axis in
  :data:`AXES` order other than ``epsilon``; else (only ε varies) ``epsilon``. Labels that all
  read as numbers are placed at their values (a log axis when they span more than a factor of
  50); otherwise every label is a categorical tick, the numeric ones first in increasing order,
  then the others in grid order (``visit_count``, ``linear:0.5:0.05:100%``).
- **One line per (algorithm, ε schedule)** (per algorithm when ε is x or varies nowhere); a
  colour per algorithm, a line style per ε schedule (the same schedule, the same style).
- **One column of panels per γ value** when γ varies and is not x.
- **Every other axis** (episodes, max_steps, q_init, ...) is held, for each line (and γ column),
  at the values that maximise that line's mean ratio of reaching summed over its x points (the
  combination of those axes, jointly; ties: the first in grid order); the caption lists them.
- An algorithm whose settings have no x axis at all (e.g. Q-learning when only Monte Carlo and
  SARSA vary α) is drawn flat and dashed over the whole x range at its best setting; one with no
  γ axis appears in every γ column. A setting lacking an axis that other settings of its
  (lake, algorithm) have (a store grown by an axis) is taken at the label ``default``.

``heatmap_<lake>_<environment>.png`` (kind ``"heatmap"``): one panel per algorithm that has at
least two varying axes there, ε (rows) × α (columns) (an axis that does not vary is replaced
by the first other varying axis in :data:`AXES` order), the colour the mean ratio of reaching
(one scale, 0 to 1, for every panel), each cell annotated ``72% / 4/5`` (mean ratio of reaching
/ seeds with a correct policy of seeds run); other axes held at their best as above (the sum is
then over the panel's cells), stated in the panel's title. One file per (lake, environment),
with a panel per algorithm, rather than one per (lake, environment, algorithm): on a big grid
(the example ``sweep``, ``frozenlab/examples/sweep.toml``: 21 lakes × 2 environments) that
is 42 files instead of 86, and the algorithms are compared on one colour scale.

:func:`plan` returns no job when no (lake, algorithm) has more than one setting, and no
figure for a (lake, environment) where nothing varies. It makes no picture: the jobs carry plain
data (lists, arrays, strings) for the report's drawing workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..algorithms import ALGORITHMS, LABELS
from ..study.ids import AXES, DEFAULT_SETTING, parse_setting_id
from .columns import file_stem, flags, ordered
from .reference import ENVIRONMENTS, LAKES

__all__ = ["AXIS_NAMES", "SECTION", "DEFAULT_LABEL", "Job", "plan"]

#: How an axis is named on a figure.
AXIS_NAMES = {"episodes": "episodes", "max_steps": "step limit", "epsilon": "ε",
              "alpha": "α (step size)", "gamma": "γ", "q_init": "initial Q",
              "check_every": "check every", "first_visit": "first visit",
              "learn_truncated": "learn truncated"}
#: The report section these figures belong to.
SECTION = "Sensitivity to the hyperparameters"
#: The id of a setting with no axis, and the label of an axis a setting lacks.
DEFAULT_LABEL = DEFAULT_SETTING
_SHORT = {"epsilon": "ε", "alpha": "α", "gamma": "γ"}


@dataclass(frozen=True)
class Job:
    """One figure to draw: ``render_job(kind, args)`` gives its PNG (a list of one bytes
    object), to be written as ``figures/<file>``.

    - ``file``: the file name, ``sensitivity_<lake>_<environment>.png`` or
      ``heatmap_<lake>_<environment>.png`` (stems by :func:`frozenlab.report.columns.file_stem`);
    - ``kind``: ``"sensitivity"`` or ``"heatmap"``, a key of ``figures.BUILDERS``;
    - ``args``: the builder's keyword arguments, plain data;
    - ``title``: a short title for the report's list of figures;
    - ``caption``: what the figure holds fixed and how (the held-at-best values).
    """

    file: str
    kind: str
    args: dict = field(repr=False)
    title: str
    caption: str


# ---------------------------------------------------------------------------- setting ids
def _axis_order(keys) -> list[str]:
    """``keys`` in the order of a setting id's axes (``study.ids.AXES``), unknown ones after
    them, sorted."""
    keys = set(keys)
    return [k for k in AXES if k in keys] + sorted(keys - set(AXES))


def _number(label: str) -> float | None:
    """The label's value if it reads as a finite number (``"0.1"``, ``"3000"``, ``"1e-05"``)."""
    try:
        x = float(label)
    except ValueError:
        return None
    return x if math.isfinite(x) else None


def _label_order(labels) -> list[str]:
    """Labels without repeats: those that read as numbers in increasing order, then the others
    in the order given (grid order)."""
    labels = list(dict.fromkeys(labels))
    numeric = sorted((lb for lb in labels if _number(lb) is not None),
                     key=lambda lb: (_number(lb), lb))
    return numeric + [lb for lb in labels if _number(lb) is None]


def _name(algorithm: str) -> str:
    return LABELS.get(algorithm, algorithm)


def _held_text(held: dict[str, str]) -> str:
    return ", ".join(f"{k}={v}" for k, v in held.items())


# ---------------------------------------------------------------------------- the points
@dataclass
class _Point:
    """One setting of one (lake, environment, algorithm): its labels and its seeds' values."""

    labels: dict[str, str]
    reaching: np.ndarray  # ratio of reaching per seed
    correct: np.ndarray  # 1.0 where the seed found a correct policy, else 0.0
    order: int  # grid order (first row of the setting in the results)

    @property
    def mean(self) -> float:
        finite = self.reaching[np.isfinite(self.reaching)]
        return float(finite.mean()) if finite.size else math.nan

    def label(self, key: str) -> str:
        return self.labels.get(key, DEFAULT_LABEL)


REQUIRED = ("lake", "environment", "algorithm", "ratio_reaching", "found_correct")


def _points(results: pd.DataFrame) -> dict[tuple[str, str, str], list[_Point]]:
    """The settings of each (lake, environment, algorithm), in grid order."""
    frame = results.assign(_order=np.arange(len(results)))
    if "seed" in frame.columns:
        frame = frame.sort_values(["seed", "_order"], kind="stable")
    out: dict[tuple[str, str, str], list[_Point]] = {}
    keys = ["lake", "environment", "algorithm", "setting"]
    for (lake, env, algorithm, sid), rows in frame.groupby(keys, sort=False, dropna=False):
        reaching = pd.to_numeric(rows["ratio_reaching"], errors="coerce").to_numpy(dtype=float)
        correct = flags(rows["found_correct"]).astype(float)
        out.setdefault((str(lake), str(env), str(algorithm)), []).append(
            _Point(parse_setting_id(sid), reaching, correct, int(rows["_order"].min())))
    for points in out.values():
        points.sort(key=lambda p: p.order)
    return out


def _varying(points: list[_Point]) -> list[str]:
    """The axes with more than one label among ``points``, in :data:`AXES` order."""
    keys = _axis_order({k for p in points for k in p.labels})
    return [k for k in keys if len({p.label(k) for p in points}) > 1]


def _best(points: list[_Point], fixed: tuple[str, ...]) -> tuple[dict[str, str], list[_Point]]:
    """Hold every axis of ``points`` but ``fixed`` at its best: group the points by the labels
    of the other axes, and keep the group whose points' mean ratios of reaching sum highest
    (NaN counted as 0; ties: the first in grid order). Returns the labels held (of the axes that
    vary between the groups) and the group's points, in grid order."""
    keys = [k for k in _axis_order({k for p in points for k in p.labels}) if k not in fixed]
    groups: dict[tuple[str, ...], list[_Point]] = {}
    for p in points:
        groups.setdefault(tuple(p.label(k) for k in keys), []).append(p)
    scores = {g: float(np.nansum([p.mean for p in members])) for g, members in groups.items()}
    best = max(groups, key=lambda g: scores[g])  # max keeps the first of equal scores
    held = {k: best[i] for i, k in enumerate(keys) if len({g[i] for g in groups}) > 1}
    return held, groups[best]


# ---------------------------------------------------------------------------- the plan
def plan(results: pd.DataFrame) -> list[Job]:
    """The sensitivity figures and heatmaps of a grid study's ``results`` (one row per run, as
    ``study.store.load_results`` gives: ``lake``, ``environment``, ``algorithm``, ``setting``,
    ``seed``, ``ratio_reaching``, ``found_correct``), as :class:`Job` s: for each (lake,
    environment) with a varying axis, the sensitivity figure, then the heatmap if an algorithm
    there has two varying axes; lakes, environments and algorithms in the report's order.
    Empty when no (lake, algorithm) has more than one setting (results without a ``setting``
    column have one each). See the module docstring for what each figure shows."""
    if not isinstance(results, pd.DataFrame):
        raise ValueError(f"results: expected a pandas DataFrame (one row per run), got "
                         f"{type(results).__name__}")
    if "setting" not in results.columns or results.empty:
        return []
    missing = [c for c in REQUIRED if c not in results.columns]
    if missing:
        raise ValueError(f"results: missing column(s) {', '.join(missing)} (expected those of "
                         "study.store.load_results)")
    for sid in results["setting"].unique():  # a malformed id is refused even without a grid
        parse_setting_id(sid)
    per_pair = results.groupby([results["lake"].astype(str), results["algorithm"].astype(str)])
    if not (per_pair["setting"].nunique() > 1).any():
        return []
    points = _points(results)
    jobs: list[Job] = []
    for lake in ordered(results["lake"], LAKES):
        at_lake = results[results["lake"].astype(str) == lake]
        for env in ordered(at_lake["environment"], ENVIRONMENTS):
            cell = {a: points[(lake, env, a)] for a in ordered(at_lake["algorithm"], ALGORITHMS)
                    if (lake, env, a) in points}
            if not any(_varying(p) for p in cell.values()):
                continue
            jobs.append(_sensitivity_job(lake, env, cell))
            heatmap = _heatmap_job(lake, env, cell)
            if heatmap is not None:
                jobs.append(heatmap)
    return jobs


def _x_axis(varying: list[str]) -> str:
    """The sensitivity figure's x axis among the axes that vary (see the module docstring)."""
    if "alpha" in varying:
        return "alpha"
    others = [k for k in varying if k != "epsilon"]
    return others[0] if others else "epsilon"


def _sensitivity_job(lake: str, env: str, cell: dict[str, list[_Point]]) -> Job:
    varying = _axis_order({k for p in cell.values() for k in _varying(p)})
    x = _x_axis(varying)
    split = "epsilon" in varying and x != "epsilon"
    by_gamma = "gamma" in varying and x != "gamma"
    has = {a: {k for p in pts for k in p.labels} for a, pts in cell.items()}
    eps_labels = _label_order(p.label("epsilon") for a, pts in cell.items() for p in pts
                              if split and "epsilon" in has[a])
    gammas = _label_order(p.label("gamma") for a, pts in cell.items() for p in pts
                          if by_gamma and "gamma" in has[a])
    columns = gammas if by_gamma else [""]

    # the lines: (algorithm, ε schedule, γ column), each with its other axes held at their best
    drawn = []  # (algorithm, eps label or None, column or -1, held, points)
    for algorithm, pts in cell.items():
        eps_groups = ([(e, [p for p in pts if p.label("epsilon") == e])
                       for e in _label_order(p.label("epsilon") for p in pts)]
                      if split and "epsilon" in has[algorithm] else [(None, pts)])
        for eps, eps_pts in eps_groups:
            gamma_groups = ([(columns.index(g), [p for p in eps_pts if p.label("gamma") == g])
                             for g in _label_order(p.label("gamma") for p in eps_pts)]
                            if by_gamma and "gamma" in has[algorithm] else [(-1, eps_pts)])
            for column, line_pts in gamma_groups:
                fixed = tuple(k for k, on in (("epsilon", split), ("gamma", by_gamma)) if on)
                fixed += (x,)
                held, best = _best(line_pts, fixed)
                drawn.append((algorithm, eps, column, held, best))

    flat_x = [x not in has[a] for a, *_ in drawn]
    ticks = _label_order(p.label(x) for (_a, _e, _c, _h, best), flat in zip(drawn, flat_x,
                                                                           strict=True)
                         if not flat for p in best)
    numeric = bool(ticks) and all(_number(t) is not None for t in ticks)
    position = {t: (float(t) if numeric else float(i)) for i, t in enumerate(ticks)}
    lines, held_notes = [], []
    for (algorithm, eps, column, held, best), flat in zip(drawn, flat_x, strict=True):
        label = _name(algorithm) + (f", ε {eps}" if eps is not None else "")
        if flat:
            label += f" ({_SHORT.get(x, x)} fixed)"
            best = best[:1]
        else:  # one point per x label, in x order
            first: dict[str, _Point] = {}
            for p in best:
                first.setdefault(p.label(x), p)
            best = sorted(first.values(), key=lambda p: position[p.label(x)])
        lines.append({
            "label": label, "algorithm": algorithm,
            "style": eps_labels.index(eps) if eps is not None else 0,
            "column": column,
            "x": None if flat else [position[p.label(x)] for p in best],
            "reaching": [p.reaching for p in best],
            "correct": [p.correct for p in best],
            "held": held,
        })
        if held:
            where = label + (f", γ = {columns[column]}" if column >= 0 else "")
            held_notes.append(f"{where}: {_held_text(held)}")
    x_name = AXIS_NAMES.get(x, x)
    title = (f"Sensitivity to {x_name}, {lake} lake, {env} environment\n"
             "mean over seeds, 95% bootstrap interval of each point")
    caption = (f"x: {x_name}; one line per algorithm"
               + (" and ε schedule" if split else "")
               + ("; one column per γ" if by_gamma else "") + ".")
    if held_notes:
        caption += (" Other axes held, for each line, at the values with the highest mean ratio "
                    "of reaching summed over its points: " + "; ".join(held_notes) + ".")
    if any(flat_x):
        caption += (f" Dashed: an algorithm whose settings do not vary {x_name}, at its best "
                    "setting.")
    args = {"title": title, "x_label": x_name, "ticks": ticks,
            "positions": [position[t] for t in ticks], "categorical": not numeric,
            "columns": [f"γ = {g}" for g in columns] if by_gamma else [""], "lines": lines}
    return Job(f"sensitivity_{file_stem(lake, env)}.png", "sensitivity", args,
               f"Sensitivity to {x_name}, {lake} lake, {env} environment", caption)


def _heatmap_axes(varying: list[str]) -> tuple[str, str]:
    """Rows and columns of an algorithm's heatmap: ε and α, or in place of one that does not
    vary the first other varying axis in :data:`AXES` order."""
    rows = "epsilon" if "epsilon" in varying else next(k for k in varying if k != "alpha")
    cols = "alpha" if "alpha" in varying else next(k for k in varying if k != rows)
    return rows, cols


def _heatmap_job(lake: str, env: str, cell: dict[str, list[_Point]]) -> Job | None:
    panels, notes = [], []
    for algorithm, pts in cell.items():
        varying = _varying(pts)
        if len(varying) < 2:
            continue
        row_key, col_key = _heatmap_axes(varying)
        held, best = _best(pts, (row_key, col_key))
        rows = _label_order(p.label(row_key) for p in best)
        cols = _label_order(p.label(col_key) for p in best)
        mean = np.full((len(rows), len(cols)), np.nan)
        correct = np.zeros((len(rows), len(cols)), dtype=np.int64)
        seeds = np.zeros((len(rows), len(cols)), dtype=np.int64)
        filled = np.zeros((len(rows), len(cols)), dtype=bool)
        for p in best:
            i, j = rows.index(p.label(row_key)), cols.index(p.label(col_key))
            if filled[i, j]:
                continue
            filled[i, j] = True
            mean[i, j] = p.mean
            correct[i, j] = int(p.correct.sum())
            seeds[i, j] = p.correct.size
        title = _name(algorithm) + (f"\nheld at {_held_text(held)}" if held else "")
        panels.append({"algorithm": algorithm, "title": title,
                       "row_label": AXIS_NAMES.get(row_key, row_key),
                       "col_label": AXIS_NAMES.get(col_key, col_key),
                       "rows": rows, "cols": cols, "mean": mean, "correct": correct,
                       "seeds": seeds, "held": held})
        if held:
            notes.append(f"{_name(algorithm)}: {_held_text(held)}")
    if not panels:
        return None
    title = (f"Mean ratio of reaching (colour) / seeds with a correct policy, {lake} lake, "
             f"{env} environment")
    caption = ("Each cell: the mean ratio of reaching over seeds / the seeds whose final greedy "
               "policy is correct, of the seeds run.")
    if notes:
        caption += (" Other axes held at the values with the highest mean ratio of reaching "
                    "summed over the panel's cells: " + "; ".join(notes) + ".")
    return Job(f"heatmap_{file_stem(lake, env)}.png", "heatmap", {"title": title, "panels": panels},
               f"Heatmaps of the grid, {lake} lake, {env} environment", caption)
