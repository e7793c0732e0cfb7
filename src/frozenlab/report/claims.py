"""The report's claims, checked one by one against our results.

One function per claim (``claim_1`` ... ``claim_5``, in the order of ``report_tables.json``). Each
splits its claim into parts that can be measured, measures them on the results table (and on the
final greedy paths, for the path claims), and returns a :class:`Claim`: the verdict
(``supported`` when every part holds, ``not supported`` when none does, ``partly`` otherwise,
``no data`` when the study lacks the runs the claim is about) and the numbers that say so. Nothing
here is written by hand about the outcome.

Conventions: "an algorithm does X" means it does X in more than half of its seeds; rates are
pooled over the environments of a lake unless the claim names one; a difference is "similar"
when it is within 2 percentage points or its 95% bootstrap interval holds zero.

Across settings and lakes
=========================

The verdict is taken on :attr:`Evidence.results` (for a grid study, one setting per (lake,
algorithm): the calibrated one). :func:`check_claims` then asks the same claim function of
every setting of :attr:`Evidence.all_results` (the whole grid) and of every random 10x10 lake,
each time on an :class:`Evidence` restricted to those rows, and says how often the claim holds:

- **Units.** A claim that compares algorithms (1, 2, 3) is evaluated (a) at each grid point the
  algorithms share: on each lake the claim names, the rows of every algorithm it names with one
  setting id (ids are equal when their axis values are); an id that one of them lacks (an axis
  of one algorithm only, such as Monte Carlo's ``alpha = "visit_count"``) has no partner and is
  skipped (``unpaired``); a claim about two lakes (3) pairs the lakes' shared ids by their place
  in grid order (the k-th shared id of the 4x4 lake with the k-th of the 10x10 lake: the same
  grid index, as the lakes' ids differ where their values do, e.g. in ``episodes``), and the ids
  beyond the shorter lake's count as unpaired; and (b) once at each (lake, algorithm)'s **best
  setting**: the highest share of seeds that found a correct policy (``found_correct``, pooled
  over the setting's environments), then the highest mean ratio of reaching, then the first in
  grid order. A claim about each algorithm's own settings (4: each (lake, algorithm, setting)
  with its environments; 5: each setting of Monte Carlo on 10x10) is evaluated per setting, and
  (b) likewise at the best settings (claim 4: every (lake, algorithm) at its best setting,
  pooled).
- **Counts.** A unit *holds* when its verdict is ``supported``; a unit whose verdict is ``no
  data`` (a missing environment or algorithm, or, for the path claims 1 and 2, a run without a
  final path in :attr:`Evidence.paths`) is not evaluated and is counted as ``no_data``.
- **Reversed**, per claim (each excludes ``supported``):
  1. every algorithm ends on a 6-step path in most runs, but their most common paths differ;
  2. SARSA reaches the goal in most runs on paths with more cells next to a hole than the
     comparator's (Q-learning's goal paths, else the optimal path);
  3. SARSA − Q-learning's ratio of reaching on 10x10 has its 95% interval below zero;
  4. more than half of the comparisons are worse than the original environment;
  5. most Monte Carlo seeds find a correct policy on the original 10x10 lake.
- **Key number** (larger is more favourable to the claim), by which the most and least
  favourable units are chosen (holding units first, then the key number, NaN last; ties: the
  first in grid order): 1 ``min_share_6_step_path`` (the smallest share, over the three, of
  runs ending on a 6-step path); 2 ``hole_adjacency_margin`` (the comparator's share of path
  cells next to a hole minus SARSA's); 3 ``sarsa_minus_q_10x10``; 4 ``share_improved``;
  5 ``variant_margin`` (the smaller of the reshaped and valid shares of seeds that found a
  correct policy minus the original's).
- **Robustness** (over the units of (a), or of the per-setting claims): ``robust`` when the
  claim holds in at least 75% of them, ``reversed`` when its reversal holds in at least half,
  ``fragile`` otherwise; None with fewer than 2 units evaluated.
- **Random lakes.** The claims about the 10x10 lake (2, 3 and 5; claim 3 keeps its 4x4 rows)
  are also evaluated with the 10x10 lake replaced by each lake ``<base>-<k>`` of size 10x10
  (its size from :attr:`Evidence.lakes`, else the results' ``model`` column, ``lake 10x10``):
  ``across_lakes``. A random lake's rows per algorithm are those of ``results``, else its one
  setting in ``all_results``, else the setting the algorithm has on 10x10 in ``results``, else
  its best setting.

:attr:`Claim.across_settings` is None when no (lake, algorithm) the claim names has more than
one setting, and :attr:`Claim.across_lakes` when there is no random 10x10 lake (or the claim is
not about 10x10), so a single-setting study's claims are exactly those of the verdict alone.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import cast

import numpy as np
import pandas as pd

from ..algorithms import LABELS
from ..metrics import bootstrap_ci, bootstrap_diff_ci
from .reference import claims as reference_claims

__all__ = ["Claim", "Evidence", "check_claims", "CLAIM_CHECKS", "hole_adjacency",
           "across_settings", "across_lakes", "random_lakes", "best_settings_by_cell",
           "SUPPORTED", "NOT_SUPPORTED", "PARTLY", "NO_DATA", "ROBUST", "REVERSED", "FRAGILE"]

SUPPORTED, NOT_SUPPORTED, PARTLY, NO_DATA = "supported", "not supported", "partly", "no data"
#: |difference| of two ratios below which they count as similar.
SIMILAR = 0.02


@dataclass
class Claim:
    """A claim of the report and what our data says about it."""

    number: int
    text: str
    verdict: str
    parts: list[tuple[str, bool | None]] = field(default_factory=list)  # (statement, holds)
    numbers: dict = field(default_factory=dict)
    details: list[str] = field(default_factory=list)
    #: the claim in every setting of the grid (see the module docstring), or None
    across_settings: dict | None = None
    #: the claim on every random 10x10 lake, or None
    across_lakes: dict | None = None
    #: ``robust``, ``reversed`` or ``fragile`` across settings; None with fewer than 2
    robustness: str | None = None

    def to_dict(self) -> dict:
        return {"number": self.number, "text": self.text, "verdict": self.verdict,
                "parts": [{"statement": s, "holds": h} for s, h in self.parts],
                "numbers": _jsonable(self.numbers), "details": list(self.details),
                "across_settings": _jsonable(self.across_settings),
                "across_lakes": _jsonable(self.across_lakes), "robustness": self.robustness}


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


@dataclass
class Evidence:
    """What the claims are measured on: the results table (one row per run), and for the path
    claims the final greedy path of each run (``run_id -> states``), the lake of each lake name,
    and an optimal path per lake (value iteration) to compare against.

    ``all_results`` is the whole grid (every setting and lake) that the claims are also checked
    across; None means ``results`` itself. ``paths`` may cover runs of either."""

    results: pd.DataFrame
    paths: dict = field(default_factory=dict)
    lakes: dict = field(default_factory=dict)
    optimal_paths: dict = field(default_factory=dict)
    all_results: pd.DataFrame | None = None

    def __post_init__(self):
        if self.all_results is None:
            return
        if not isinstance(self.all_results, pd.DataFrame):
            raise ValueError(f"all_results: expected a pandas DataFrame or None, got "
                             f"{type(self.all_results).__name__}")
        missing = [c for c in ("run_id", "lake", "environment", "algorithm")
                   if c not in self.all_results.columns]
        if missing:
            raise ValueError(f"all_results: expected the columns run_id, lake, environment, "
                             f"algorithm, lacks {', '.join(missing)}")

    @property
    def grid(self) -> pd.DataFrame:
        """The rows the claims are checked across: ``all_results``, else ``results``."""
        return self.results if self.all_results is None else self.all_results

    def rows(self, algorithm=None, lake=None, environment=None) -> pd.DataFrame:
        r = self.results
        mask = np.ones(len(r), dtype=bool)
        for column, value in (("algorithm", algorithm), ("lake", lake),
                              ("environment", environment)):
            if value is not None:
                mask &= r[column].to_numpy(dtype=object) == value
        return r[mask]


def _verdict(parts) -> str:
    held = [h for _, h in parts]
    if any(h is None for h in held):
        return NO_DATA
    if all(held):
        return SUPPORTED
    if not any(held):
        return NOT_SUPPORTED
    return PARTLY


def _pct(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:.1f}%"


def _flags(series) -> np.ndarray:
    return np.array([bool(v) if v is not None and not (isinstance(v, float) and math.isnan(v))
                     else False for v in series], dtype=bool)


def hole_adjacency(lake, path) -> float:
    """Share of the non-terminal cells on ``path`` that have a hole as a 4-neighbour (lower = the
    path keeps further from the holes)."""
    grid = lake.grid
    nrows, ncols = lake.shape
    cells = [divmod(int(s), ncols) for s in path]
    cells = [(r, c) for r, c in cells if grid[r, c] not in "HG"]
    if not cells:
        return math.nan
    near = 0
    for r, c in cells:
        for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < nrows and 0 <= cc < ncols and grid[rr, cc] == "H":
                near += 1
                break
    return near / len(cells)


def _goal_paths(evidence: Evidence, rows: pd.DataFrame) -> list[tuple | None]:
    """Each run's final greedy path if it ends at the goal, else None."""
    return [_goal_path(evidence, run_id, lake)
            for run_id, lake in zip(rows["run_id"], rows["lake"], strict=True)]


def _goal_path(evidence: Evidence, run_id, lake_name) -> tuple | None:
    """The run's final greedy path if it ends at the goal, else None."""
    path = evidence.paths.get(run_id)
    lake = evidence.lakes.get(lake_name)
    if path is None or lake is None:
        return None
    r, c = divmod(int(path[-1]), lake.ncols)
    return tuple(int(s) for s in path) if lake.grid[r, c] == "G" else None


# ---------------------------------------------------------------------------- the claims
def claim_1(evidence: Evidence, text: str) -> Claim:
    """On 4x4 all three algorithms choose the same 6-step path."""
    algorithms = ("mc", "sarsa", "q_learning")
    numbers, details = {}, []
    modal = {}
    share6 = {}
    for algorithm in algorithms:
        rows = evidence.rows(algorithm, "4x4")
        if rows.empty or not evidence.paths:
            return Claim(1, text, NO_DATA, [(f"{LABELS[algorithm]} ran on 4x4", None)])
        goal_paths = _goal_paths(evidence, rows)
        six = [p for p in goal_paths if p is not None and len(p) - 1 == 6]
        share6[algorithm] = len(six) / len(rows)
        counts = Counter(six)
        modal[algorithm] = counts.most_common(1)[0][0] if counts else None
        numbers[algorithm] = {"seeds": len(rows), "share_6_step_path": share6[algorithm],
                              "modal_path": list(modal[algorithm]) if modal[algorithm] else None,
                              "modal_path_share": (counts.most_common(1)[0][1] / len(rows)
                                                   if counts else 0.0)}
        details.append(f"{LABELS[algorithm]}: {_pct(share6[algorithm])} of {len(rows)} runs end "
                       f"on a 6-step path to the goal; most common path "
                       f"{_fmt_path(modal[algorithm])} "
                       f"({_pct(numbers[algorithm]['modal_path_share'])} of runs)")
    same = len({modal[a] for a in algorithms}) == 1 and modal[algorithms[0]] is not None
    parts: list[tuple[str, bool | None]]
    parts = [("each algorithm ends on a 6-step path in most runs",
              all(share6[a] > 0.5 for a in algorithms)),
             ("the most common path is the same for all three", same)]
    return Claim(1, text, _verdict(parts), parts, numbers, details)


def _fmt_path(path) -> str:
    return "none" if path is None else "→".join(str(s) for s in path)


def claim_2(evidence: Evidence, text: str) -> Claim:
    """On 10x10 Q-learning learns an optimal policy that moves directly to the goal; SARSA learns
    a near-optimal policy that first moves away from holes."""
    lake = evidence.lakes.get("10x10")
    q_rows = evidence.rows("q_learning", "10x10")
    s_rows = evidence.rows("sarsa", "10x10")
    if q_rows.empty or s_rows.empty or lake is None or not evidence.paths:
        return Claim(2, text, NO_DATA, [("Q-learning and SARSA ran on 10x10", None)])
    shortest = lake.shortest_path_length()
    q_paths = _goal_paths(evidence, q_rows)
    s_paths = _goal_paths(evidence, s_rows)
    q_optimal = sum(p is not None and len(p) - 1 == shortest for p in q_paths) / len(q_rows)
    s_correct = [p for p in s_paths if p is not None]
    s_share = len(s_correct) / len(s_rows)
    q_correct = [p for p in q_paths if p is not None]
    comparator = "Q-learning's paths"
    if q_correct:
        q_adj = float(np.mean([hole_adjacency(lake, p) for p in q_correct]))
    elif evidence.optimal_paths.get("10x10") is not None:
        q_adj = hole_adjacency(lake, evidence.optimal_paths["10x10"])
        comparator = "the optimal path of value iteration"
    else:
        q_adj = math.nan
    s_adj = float(np.mean([hole_adjacency(lake, p) for p in s_correct])) if s_correct else math.nan
    s_len = float(np.mean([len(p) - 1 for p in s_correct])) if s_correct else math.nan
    away = s_share > 0.5 and math.isfinite(q_adj) and math.isfinite(s_adj) and s_adj < q_adj
    numbers = {"shortest_path_length": shortest, "q_learning_share_optimal": q_optimal,
               "sarsa_share_correct": s_share, "sarsa_mean_path_length": s_len,
               "sarsa_hole_adjacency": s_adj, "comparator_hole_adjacency": q_adj,
               "comparator": comparator}
    details = [
        f"Q-learning: {_pct(q_optimal)} of {len(q_rows)} runs end on a shortest "
        f"({shortest}-step) path",
        f"SARSA: {_pct(s_share)} of {len(s_rows)} runs reach the goal"
        + (f", mean path length {s_len:.1f} steps" if s_correct else ""),
        f"cells of the path next to a hole: SARSA {_pct(s_adj)}, {comparator} {_pct(q_adj)}",
    ]
    parts: list[tuple[str, bool | None]]
    parts = [("Q-learning ends on a shortest path in most runs", q_optimal > 0.5),
             ("SARSA reaches the goal in most runs on paths that keep further from the holes",
              away)]
    return Claim(2, text, _verdict(parts), parts, numbers, details)


def _ratio_by_algorithm(evidence: Evidence, lake: str) -> dict[str, np.ndarray]:
    out = {}
    for algorithm in ("mc", "sarsa", "q_learning"):
        rows = evidence.rows(algorithm, lake)
        if not rows.empty:
            out[algorithm] = pd.to_numeric(rows["ratio_reaching"]).to_numpy(dtype=float)
    return out


def claim_3(evidence: Evidence, text: str, *, cell_intervals: bool = True) -> Claim:
    """Monte Carlo performs worst on both maps; SARSA and Q-learning are similar on 4x4; SARSA
    beats Q-learning on 10x10 (ratio of reaching).

    ``cell_intervals=False`` leaves out the interval of each algorithm's mean (NaN), which the
    verdict does not use (the claim across settings runs it so)."""
    small, big = _ratio_by_algorithm(evidence, "4x4"), _ratio_by_algorithm(evidence, "10x10")
    if len(small) < 3 or len(big) < 3:
        return Claim(3, text, NO_DATA, [("all three algorithms ran on 4x4 and 10x10", None)])
    numbers, details = {}, []
    worst = True
    for lake, data in (("4x4", small), ("10x10", big)):
        means = {a: (bootstrap_ci(v) if cell_intervals else _mean_only(v))
                 for a, v in data.items()}
        numbers[lake] = {a: {"mean": m, "low": lo, "high": hi} for a, (m, lo, hi) in
                         means.items()}
        worst &= means["mc"][0] < min(means["sarsa"][0], means["q_learning"][0])
        details.append(f"{lake} ratio of reaching: " + ", ".join(
            f"{LABELS[a]} {_pct(m)} [{_pct(lo)}, {_pct(hi)}]" for a, (m, lo, hi) in
            means.items()))
    d4 = bootstrap_diff_ci(small["sarsa"], small["q_learning"])
    d10 = bootstrap_diff_ci(big["sarsa"], big["q_learning"])
    similar = abs(d4[0]) <= SIMILAR or (d4[1] <= 0.0 <= d4[2])
    beats = d10[1] > 0.0
    numbers["sarsa_minus_q_4x4"] = dict(zip(("mean", "low", "high"), d4, strict=True))
    numbers["sarsa_minus_q_10x10"] = dict(zip(("mean", "low", "high"), d10, strict=True))
    details.append(f"SARSA − Q-learning: 4x4 {100 * d4[0]:+.1f} points [{100 * d4[1]:+.1f}, "
                   f"{100 * d4[2]:+.1f}], 10x10 {100 * d10[0]:+.1f} points "
                   f"[{100 * d10[1]:+.1f}, {100 * d10[2]:+.1f}]")
    parts: list[tuple[str, bool | None]]
    parts = [("Monte Carlo has the lowest ratio of reaching on both lakes", bool(worst)),
             ("SARSA and Q-learning are similar on 4x4 (within 2 points or interval holds 0)",
              bool(similar)),
             ("SARSA's ratio of reaching beats Q-learning's on 10x10 (interval above 0)",
              bool(beats))]
    return Claim(3, text, _verdict(parts), parts, numbers, details)


def _mean_only(values) -> tuple[float, float, float]:
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    return (float(x.mean()) if x.size else math.nan), math.nan, math.nan


def claim_4(evidence: Evidence, text: str) -> Claim:
    """Reshaping the reward and taking only valid actions improve performance and efficiency in
    most cases."""
    improved = worse = tied = 0
    cases = []
    r = evidence.results
    algorithms, lakes, envs = (r[c].to_numpy(dtype=object)
                               for c in ("algorithm", "lake", "environment"))
    measures: dict[str, np.ndarray] = {}  # each metric of every row, read when first needed
    pairs = {(a, lk) for a, lk in zip(algorithms, lakes, strict=True)
             if not (pd.isna(a) or pd.isna(lk))}
    for algorithm, lake in sorted(pairs):  # the order of a sorted groupby
        cell = (algorithms == algorithm) & (lakes == lake)
        base = cell & (envs == "original")
        if not base.any():
            continue
        for variant in ("reshaped", "valid"):
            rows = cell & (envs == variant)
            if not rows.any():
                continue
            for metric, better in (("ratio_reaching", 1), ("episodes_to_correct", -1)):
                if metric not in measures:
                    measures[metric] = _efficiency(r, metric)
                a, b = measures[metric][rows], measures[metric][base]
                delta = float(np.mean(a) - np.mean(b))
                if delta * better > 0:
                    improved += 1
                elif delta == 0:
                    tied += 1
                else:
                    worse += 1
                cases.append({"algorithm": algorithm, "lake": lake, "variant": variant,
                              "metric": metric, "variant_mean": float(np.mean(a)),
                              "original_mean": float(np.mean(b)),
                              "improved": bool(delta * better > 0)})
    total = improved + worse + tied
    if total == 0:
        return Claim(4, text, NO_DATA, [("an environment variant ran beside the original",
                                         None)])
    share = improved / total
    numbers = {"comparisons": total, "improved": improved, "worse": worse, "tied": tied,
               "share_improved": share, "cases": cases}
    details = [f"{improved} of {total} comparisons improve on the original environment "
               f"({worse} worse, {tied} tied); performance = mean ratio of reaching, efficiency "
               f"= mean episodes to a correct policy (a run that never finds one counts as its "
               f"training length)"]
    for variant in ("reshaped", "valid"):
        mine = [c for c in cases if c["variant"] == variant]
        if mine:
            details.append(f"{variant}: {sum(c['improved'] for c in mine)} of {len(mine)} "
                           "improve")
    parts: list[tuple[str, bool | None]]
    parts = [("more than half of the comparisons improve", share > 0.5),
             ("at least a quarter of the comparisons improve", share >= 0.25)]
    return Claim(4, text, _verdict(parts), parts, numbers, details)


def _efficiency(rows: pd.DataFrame, metric: str) -> np.ndarray:
    values = pd.to_numeric(rows[metric], errors="coerce").to_numpy(dtype=float)
    if metric == "episodes_to_correct":  # censored: never = the whole training
        episodes = pd.to_numeric(rows["episodes"], errors="coerce").to_numpy(dtype=float)
        values = np.where(np.isfinite(values), values, episodes)
    return values


def claim_5(evidence: Evidence, text: str) -> Claim:
    """On the original 10x10 lake Monte Carlo finds no correct policy unless the reward is
    reshaped or only valid actions are taken."""
    share = {}
    for env in ("original", "reshaped", "valid"):
        rows = evidence.rows("mc", "10x10", env)
        if rows.empty:
            return Claim(5, text, NO_DATA, [(f"Monte Carlo ran on 10x10 {env}", None)])
        share[env] = (float(_flags(rows["found_correct"]).mean()), len(rows))
    numbers = {env: {"share_found_correct": s, "seeds": n} for env, (s, n) in share.items()}
    details = [", ".join(f"{env}: {round(s * n)}/{n} seeds found a correct policy"
                         for env, (s, n) in share.items())]
    parts: list[tuple[str, bool | None]]
    parts = [("no seed finds a correct policy on the original 10x10 lake",
              share["original"][0] == 0.0),
             ("most seeds do with the reshaped reward", share["reshaped"][0] > 0.5),
             ("most seeds do with valid actions only", share["valid"][0] > 0.5)]
    return Claim(5, text, _verdict(parts), parts, numbers, details)


CLAIM_CHECKS = (claim_1, claim_2, claim_3, claim_4, claim_5)


# ---------------------------------------------------------------------------- across settings
ROBUST, REVERSED, FRAGILE = "robust", "reversed", "fragile"
#: share of the units evaluated in which a claim holds for it to be robust
ROBUST_SHARE = 0.75
#: share of the units evaluated in which its reversal holds for a claim to be reversed
REVERSED_SHARE = 0.5
_THREE = ("mc", "sarsa", "q_learning")
_RANDOM_LAKE = re.compile(r"^(?P<base>.+)-(?P<k>\d+)$")
_MODEL_SIZE = re.compile(r"^lake (\d+)x(\d+)$")


@dataclass(frozen=True)
class _Scope:
    """What a claim is about, for checking it across settings and lakes."""

    algorithms: tuple[str, ...] | None  # None: every algorithm of the grid
    lakes: tuple[str, ...] | None       # None: every lake
    compares: bool                      # compares algorithms: units are shared setting ids
    paths: bool                         # needs every run's final greedy path
    about_10x10: bool                   # checked on random 10x10 lakes too
    key: str                            # its key number (larger: more favourable)
    value: Callable[[Claim], float]
    reversed: Callable[[Claim], bool]
    options: dict = field(default_factory=dict)  # keywords of the check, across settings


def _c5_share(claim: Claim, env: str) -> float:
    return float(claim.numbers[env]["share_found_correct"])


_SCOPES = {
    1: _Scope(_THREE, ("4x4",), True, True, False, "min_share_6_step_path",
              lambda c: min(float(c.numbers[a]["share_6_step_path"]) for a in _THREE),
              lambda c: c.parts[0][1] is True and c.parts[1][1] is False),
    2: _Scope(("sarsa", "q_learning"), ("10x10",), True, True, True, "hole_adjacency_margin",
              lambda c: (float(c.numbers["comparator_hole_adjacency"])
                         - float(c.numbers["sarsa_hole_adjacency"])),
              lambda c: (c.numbers["sarsa_share_correct"] > 0.5
                         and c.numbers["sarsa_hole_adjacency"]
                         > c.numbers["comparator_hole_adjacency"])),
    3: _Scope(_THREE, ("4x4", "10x10"), True, False, True, "sarsa_minus_q_10x10",
              lambda c: float(c.numbers["sarsa_minus_q_10x10"]["mean"]),
              lambda c: c.numbers["sarsa_minus_q_10x10"]["high"] < 0.0,
              {"cell_intervals": False}),
    4: _Scope(None, None, False, False, False, "share_improved",
              lambda c: float(c.numbers["share_improved"]),
              lambda c: c.numbers["worse"] > 0.5 * c.numbers["comparisons"]),
    5: _Scope(("mc",), ("10x10",), False, False, True, "variant_margin",
              lambda c: (min(_c5_share(c, "reshaped"), _c5_share(c, "valid"))
                         - _c5_share(c, "original")),
              lambda c: _c5_share(c, "original") > 0.5),
}


#: the columns of the results the claim functions read (the grid keeps only these, so the
#: many small tables of a grid are quick to cut)
CLAIM_COLUMNS = ("run_id", "lake", "environment", "algorithm", "seed", "episodes",
                 "ratio_reaching", "found_correct", "episodes_to_correct", "model")


def _narrow(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame``'s :data:`CLAIM_COLUMNS`, as plain numpy columns (text as Python objects:
    cutting and comparing them is quicker than Arrow strings in so many small tables)."""
    columns = {}
    for c in CLAIM_COLUMNS:
        if c in frame.columns:
            values = frame[c].to_numpy()
            columns[c] = pd.Series(values, dtype=object if values.dtype == object else None)
    return pd.DataFrame(columns)


class _Grid:
    """The rows of a grid indexed by (lake, algorithm) and setting id, each (lake, algorithm)'s
    settings in grid order (first row first), and each one's best setting."""

    def __init__(self, frame: pd.DataFrame):
        n = len(frame)
        lake = frame["lake"].astype(str).to_numpy()
        algorithm = frame["algorithm"].astype(str).to_numpy()
        setting = (frame["setting"].fillna("default").astype(str).to_numpy()
                   if "setting" in frame.columns else np.full(n, "default", dtype=object))
        keys = pd.DataFrame({"lake": lake, "algorithm": algorithm, "setting": setting})
        groups = sorted(keys.groupby(["lake", "algorithm", "setting"], sort=False).indices
                        .items(), key=lambda item: int(item[1][0]))
        #: (lake, algorithm) -> {setting id: row positions}, settings in grid order
        self.cells: dict[tuple[str, str], dict[str, np.ndarray]] = {}
        for key, positions in groups:
            lk, alg, st = cast(tuple, key)  # a 3-column groupby's keys are triples
            self.cells.setdefault((str(lk), str(alg)), {})[str(st)] = np.asarray(positions)
        #: lakes in grid order
        self.lakes = list(dict.fromkeys(lake.tolist()))
        self._found = (_flags(frame["found_correct"]) if "found_correct" in frame.columns
                       else np.zeros(n, dtype=bool))
        self._ratio = (pd.to_numeric(frame["ratio_reaching"], errors="coerce")
                       .to_numpy(dtype=float) if "ratio_reaching" in frame.columns
                       else np.full(n, math.nan))
        self._best: dict[tuple[str, str], str] = {}
        self.frame = _narrow(frame)

    def best(self, lake: str, algorithm: str) -> str:
        """The (lake, algorithm)'s best setting: the highest share of seeds with a correct
        policy, then the highest mean ratio of reaching (NaN lowest), then grid order."""
        cell = (lake, algorithm)
        if cell not in self._best:
            def score(item):
                positions = item[1]
                ratio = self._ratio[positions]
                ratio = ratio[np.isfinite(ratio)]
                return (float(self._found[positions].mean()),
                        float(ratio.mean()) if ratio.size else -math.inf)
            # max() keeps the first of equal scores: grid order breaks ties
            self._best[cell] = max(self.cells[cell].items(), key=score)[0]
        return self._best[cell]

    def take(self, positions: list[np.ndarray]) -> pd.DataFrame:
        return self.frame.iloc[np.concatenate(positions)] if positions else self.frame.iloc[:0]


def best_settings_by_cell(results: pd.DataFrame) -> dict[tuple[str, str], str]:
    """Each (lake, algorithm)'s best setting in ``results`` (one row per run), by the rule of
    the claims' best-setting comparison: the highest share of seeds with a correct policy,
    pooled over the environments, then the highest mean ratio of reaching, then grid order."""
    grid = _Grid(results)
    return {cell: grid.best(*cell) for cell in grid.cells}


def _restricted(evidence: Evidence, results: pd.DataFrame, lakes=None,
                optimal_paths=None) -> Evidence:
    return Evidence(results, evidence.paths, evidence.lakes if lakes is None else lakes,
                    evidence.optimal_paths if optimal_paths is None else optimal_paths)


def _evaluate(check, text: str, scope: _Scope, evidence: Evidence) -> Claim | None:
    """The claim on ``evidence``, or None if it has no data there (for a path claim: a run
    without a final path)."""
    if scope.paths:
        paths = evidence.paths
        if not paths or not all(rid in paths for rid in evidence.results["run_id"]):
            return None
    claim = check(evidence, text, **scope.options)
    return None if claim.verdict == NO_DATA else claim


def _record(claim: Claim, scope: _Scope, label: dict) -> dict:
    value = scope.value(claim)
    return {**label, "verdict": claim.verdict, "holds": claim.verdict == SUPPORTED,
            "reversed": bool(scope.reversed(claim)), scope.key: value}


def _robustness(n: int, holds: int, reversed_: int) -> str | None:
    if n < 2:
        return None
    if holds >= ROBUST_SHARE * n:
        return ROBUST
    if reversed_ >= REVERSED_SHARE * n:
        return REVERSED
    return FRAGILE


def _summarise(records: list[dict], scope: _Scope, count: str) -> dict:
    """Counts, robustness and the most and least favourable of the evaluated units."""
    n = len(records)
    holds = sum(r["holds"] for r in records)
    reversed_ = sum(r["reversed"] for r in records)

    def rank(r):
        v = r[scope.key]
        return (r["holds"], v if math.isfinite(v) else -math.inf)

    def public(r):
        return {k: v for k, v in r.items() if k not in ("holds", "reversed")}

    return {count: n, "holds": holds, "reversed": reversed_,
            "robustness": _robustness(n, holds, reversed_),
            "verdicts": dict(Counter(r["verdict"] for r in records)),
            "most_favourable": public(max(records, key=rank)) if records else None,
            "least_favourable": public(min(records, key=rank)) if records else None}


def _scope_cells(scope: _Scope, grid: _Grid) -> list[tuple[str, str]]:
    """The (lake, algorithm)s a claim names (compared claims: all of them, present or not;
    otherwise those of the grid)."""
    if scope.compares:
        assert scope.lakes is not None and scope.algorithms is not None
        return [(lk, alg) for lk in scope.lakes for alg in scope.algorithms]
    return [cell for cell in grid.cells
            if (scope.lakes is None or cell[0] in scope.lakes)
            and (scope.algorithms is None or cell[1] in scope.algorithms)]


def across_settings(evidence: Evidence, number: int, *, _grid: _Grid | None = None
                    ) -> dict | None:
    """Claim ``number`` in every setting of ``evidence.all_results`` (see the module
    docstring): ``{"settings": N evaluated, "holds", "reversed", "robustness", "verdicts",
    "no_data", "unpaired" (compared claims), "most_favourable", "least_favourable"`` (each
    ``{"setting", ["lake", "algorithm",] "verdict", <key number>}``), ``"best_settings"``
    (``{"holds", "reversed", "verdict", <key number>, "settings": [{"lake", "algorithm",
    "setting"}]}``)``}``; None when no (lake, algorithm) it names has two settings."""
    scope, check, text = _claim(number)
    grid = _Grid(evidence.grid) if _grid is None else _grid
    cells = _scope_cells(scope, grid)
    if not any(len(grid.cells.get(cell, {})) > 1 for cell in cells):
        return None
    records, no_data, unpaired = [], 0, 0
    units: list[tuple[dict, list[np.ndarray]]] = []
    if scope.compares:
        shared: dict[str, list[str]] = {}
        for lake in dict.fromkeys(lk for lk, _ in cells):
            mine = [cell for cell in cells if cell[0] == lake]
            ids = dict.fromkeys(s for cell in mine for s in grid.cells.get(cell, {}))
            shared[lake] = [s for s in ids if all(s in grid.cells.get(c, {}) for c in mine)]
            unpaired += len(ids) - len(shared[lake])
        n = min(len(v) for v in shared.values())
        unpaired += sum(len(v) - n for v in shared.values())
        for i in range(n):
            at = {lake: ids[i] for lake, ids in shared.items()}
            label = (next(iter(at.values())) if len(set(at.values())) == 1 else
                     " | ".join(f"{lake}: {sid}" for lake, sid in at.items()))
            units.append(({"setting": label},
                          [grid.cells[cell][shared[cell[0]][i]] for cell in cells]))
    else:
        for lk, alg in cells:
            for setting, positions in grid.cells[lk, alg].items():
                units.append(({"lake": lk, "algorithm": alg, "setting": setting}, [positions]))
    for label, positions in units:
        claim = _evaluate(check, text, scope, _restricted(evidence, grid.take(positions)))
        if claim is None:
            no_data += 1
        else:
            records.append(_record(claim, scope, label))
    out = _summarise(records, scope, "settings")
    out["no_data"] = no_data
    if scope.compares:
        out["unpaired"] = unpaired
    present = [cell for cell in cells if cell in grid.cells]
    chosen = [{"lake": lk, "algorithm": alg, "setting": grid.best(lk, alg)} for lk, alg in present]
    best = _evaluate(check, text, scope, _restricted(evidence, grid.take(
        [grid.cells[c["lake"], c["algorithm"]][c["setting"]] for c in chosen])))
    if best is None:
        out["best_settings"] = {"holds": None, "reversed": None, "verdict": NO_DATA,
                                scope.key: None, "settings": chosen}
    else:
        out["best_settings"] = {**_record(best, scope, {}), "settings": chosen}
    return out


def _lake_shape(evidence: Evidence, grid: _Grid, lake: str) -> tuple[int, int] | None:
    """A lake's (rows, columns): from ``evidence.lakes``, else the results' ``model``."""
    known = evidence.lakes.get(lake)
    if known is not None:
        return tuple(known.shape)
    if "model" in grid.frame.columns:
        cell = next((positions for (lk, _), settings in grid.cells.items() if lk == lake
                     for positions in settings.values()), None)
        if cell is not None:
            match = _MODEL_SIZE.match(str(grid.frame["model"].iloc[int(cell[0])]))
            if match:
                return int(match.group(1)), int(match.group(2))
    return None


def random_lakes(evidence: Evidence, *, _grid: _Grid | None = None) -> dict[str, list[str]]:
    """The random-lake groups of size 10x10 among the grid's lakes: ``{base: [lake, ...]}``
    for lakes named ``<base>-<k>`` (grid order)."""
    grid = _Grid(evidence.grid) if _grid is None else _grid
    groups: dict[str, list[str]] = {}
    for lake in grid.lakes:
        match = _RANDOM_LAKE.match(lake)
        if match and _lake_shape(evidence, grid, lake) == (10, 10):
            groups.setdefault(match.group("base"), []).append(lake)
    return groups


def _random_lake_rows(evidence: Evidence, grid: _Grid, lake: str, algorithm: str
                      ) -> pd.DataFrame:
    """A random lake's rows of one algorithm: those of ``results``, else its one setting in
    the grid, else the setting the algorithm has on 10x10 in ``results``, else its best."""
    r = evidence.results
    mine = r[(r["lake"] == lake).to_numpy() & (r["algorithm"] == algorithm).to_numpy()]
    if not mine.empty or (lake, algorithm) not in grid.cells:
        return _narrow(mine)
    settings = grid.cells[lake, algorithm]
    chosen = next(iter(settings))
    if len(settings) > 1:
        chosen = grid.best(lake, algorithm)
        if "setting" in r.columns:
            big = r.loc[(r["lake"] == "10x10").to_numpy()
                        & (r["algorithm"] == algorithm).to_numpy(), "setting"]
            ids = set(big.fillna("default").astype(str))
            if len(ids) == 1 and next(iter(ids)) in settings:
                chosen = next(iter(ids))
    return grid.take([settings[chosen]])


def across_lakes(evidence: Evidence, number: int, *, _grid: _Grid | None = None
                 ) -> dict | None:
    """Claim ``number`` with the 10x10 lake replaced by each random 10x10 lake (see the module
    docstring): ``{"lakes": N evaluated, "holds", "reversed", "robustness", "verdicts",
    "no_data", "groups": {base: lakes}, "most_favourable", "least_favourable"`` (each
    ``{"lake", "verdict", <key number>}``)``}``; None when the claim is not about 10x10 or the
    grid has no random 10x10 lake."""
    scope, check, text = _claim(number)
    if not scope.about_10x10:
        return None
    grid = _Grid(evidence.grid) if _grid is None else _grid
    groups = random_lakes(evidence, _grid=grid)
    if not groups:
        return None
    assert scope.lakes is not None and scope.algorithms is not None
    r = evidence.results
    others = [lk for lk in scope.lakes if lk != "10x10"]
    kept = _narrow(r[r["lake"].isin(others).to_numpy()] if others else r.iloc[:0])
    records, no_data = [], 0
    for lake in (lk for members in groups.values() for lk in members):
        frames = [_random_lake_rows(evidence, grid, lake, alg) for alg in scope.algorithms]
        frames = [f.assign(lake="10x10") for f in frames if not f.empty]
        rows = pd.concat([kept, *frames], ignore_index=True) if frames else kept
        lakes = {k: v for k, v in evidence.lakes.items() if k != "10x10"}
        optimal = {k: v for k, v in evidence.optimal_paths.items() if k != "10x10"}
        if lake in evidence.lakes:
            lakes["10x10"] = evidence.lakes[lake]
        if lake in evidence.optimal_paths:
            optimal["10x10"] = evidence.optimal_paths[lake]
        claim = _evaluate(check, text, scope, _restricted(evidence, rows, lakes, optimal))
        if claim is None:
            no_data += 1
        else:
            records.append(_record(claim, scope, {"lake": lake}))
    out = _summarise(records, scope, "lakes")
    out["no_data"] = no_data
    out["groups"] = {base: len(members) for base, members in groups.items()}
    return out


def _claim(number: int) -> tuple[_Scope, Callable[[Evidence, str], Claim], str]:
    texts = reference_claims()
    if number not in _SCOPES or number > len(texts):
        raise ValueError(f"number: expected a claim number from 1 to "
                         f"{min(len(_SCOPES), len(texts))}, got {number!r}")
    return _SCOPES[number], CLAIM_CHECKS[number - 1], texts[number - 1]


def _across_line(claim: Claim) -> str:
    """The one line the report shows of a claim across settings and lakes."""
    out = []
    s, lk = claim.across_settings, claim.across_lakes
    scope = _SCOPES[claim.number]
    if s is not None:
        unit = "grid points shared by the algorithms" if scope.compares else "settings"
        if s["settings"]:
            text = f"Across {s['settings']} {unit}: holds in {s['holds']}"
            if s["reversed"]:
                text += f", reversed in {s['reversed']}"
            if claim.robustness is not None:
                text += f" ({claim.robustness})"
        else:
            text = f"Across {unit}: none evaluated"
        extra = [f"no data in {s['no_data']}"] if s["no_data"] else []
        if s.get("unpaired"):
            extra.append(f"{s['unpaired']} without a partner skipped")
        if extra:
            text += f" [{'; '.join(extra)}]"
        best = s["best_settings"]
        if best["holds"] is None:
            verdict = "no data"
        elif best["holds"]:
            verdict = "holds"
        else:
            verdict = "reversed" if best["reversed"] else f"does not hold ({best['verdict']})"
        out.append(text)
        out.append(f"at each algorithm's best setting: {verdict}")
    if lk is not None:
        if lk["lakes"]:
            text = f"across {lk['lakes']} random 10x10 lakes: holds in {lk['holds']}"
            if lk["reversed"]:
                text += f", reversed in {lk['reversed']}"
            if lk["no_data"]:
                text += f" [no data in {lk['no_data']}]"
        else:
            text = f"across random 10x10 lakes: no data in any of the {lk['no_data']}"
        out.append(text)
    line = "; ".join(out)
    return line[:1].upper() + line[1:]


def check_claims(evidence: Evidence) -> list[Claim]:
    """Every claim of the report, in order, with its verdict on ``evidence.results`` and, for a
    grid or random lakes, how it fares across them (:attr:`Claim.across_settings`,
    :attr:`Claim.across_lakes`, :attr:`Claim.robustness` and one line of details)."""
    texts = reference_claims()
    grid = _Grid(evidence.grid)
    out = []
    for i, text in enumerate(texts):
        check = CLAIM_CHECKS[i] if i < len(CLAIM_CHECKS) else None
        if check is None:  # a claim added to the JSON without a check: say so, never guess
            out.append(Claim(i + 1, text, NO_DATA, [("no check written for this claim", None)]))
            continue
        claim = check(evidence, text)
        if i + 1 in _SCOPES:
            claim.across_settings = across_settings(evidence, i + 1, _grid=grid)
            claim.across_lakes = across_lakes(evidence, i + 1, _grid=grid)
            if claim.across_settings is not None:
                claim.robustness = claim.across_settings["robustness"]
            if claim.across_settings is not None or claim.across_lakes is not None:
                claim.details.append(_across_line(claim))
        out.append(claim)
    return out
