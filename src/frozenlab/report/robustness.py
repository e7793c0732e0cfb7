"""A claim of the report across the settings of a grid study and across random 10x10 lakes:
how often it holds, how often it is reversed, and whether it is robust.

The verdict is taken on :attr:`Evidence.results` (for a grid study, one setting per (lake,
algorithm): the calibrated one). :func:`add_robustness` (which
:func:`frozenlab.report.claims.check_claims` calls for each claim) then asks the same claim
function of every setting of :attr:`Evidence.all_results` (the whole grid) and of every random
10x10 lake, each time on an :class:`Evidence` restricted to those rows, and says how often the
claim holds:

- **Units.** A claim that compares algorithms (1, 2, 3) is evaluated (a) at each grid point the
  algorithms share: on each lake the claim names, the rows of every algorithm it names with one
  setting id (ids are equal when their axis values are); an id that one of them lacks (an axis
  of one algorithm only, such as Monte Carlo's ``alpha = "visit_count"``) has no partner and is
  skipped (``unpaired``); a claim about two lakes (3) pairs the lakes' shared ids by their place
  in grid order (the k-th shared id of the 4x4 lake with the k-th of the 10x10 lake: the same
  grid index, as the lakes' ids differ where their values do, e.g. in ``episodes``), and the ids
  beyond the shorter lake's count as unpaired; and (b) once at each (lake, algorithm)'s **best
  setting**, by the rule of :mod:`frozenlab.report.best` with the environments pooled
  (:func:`~frozenlab.report.best.best_settings_by_cell`: the highest share of seeds that found
  a correct policy, then the highest mean ratio of reaching, then the fewest mean episodes to
  a correct policy, then the first in grid order). A claim about each algorithm's own settings
  (4: each (lake, algorithm, setting) with its environments; 5: each setting of Monte Carlo on
  10x10) is evaluated per setting, and (b) likewise at the best settings (claim 4: every
  (lake, algorithm) at its best setting, pooled).
- **Counts.** A unit *holds* when its verdict is ``supported``; a unit whose verdict is ``no
  data`` (a missing environment or algorithm, or, for the path claims 1 and 2, a run without a
  final path in :attr:`Evidence.paths`) is not evaluated and is counted as ``no_data``. A unit
  counts only where the compared methods are competent (:func:`~frozenlab.report.claim_stats.
  competent`, a correct policy in half the runs: 1-3 each algorithm compared, not Monte Carlo
  in 3, whose point is that it does worst; 4 the algorithm in one environment; 5 none, it is
  about that), else it is ``incompetent`` (None without ``found_correct``).
- **Reversed**, per claim (each excludes ``supported``):
  1. paired by seed, the three share a final path less often than chance (the rate's 95%
     interval below the chance rate of :func:`~frozenlab.report.claim_stats.path_agreement`);
  2. SARSA reaches the goal in most runs on paths with more cells next to a hole than the
     comparator's (Q-learning's goal paths, else the optimal path);
  3. SARSA − Q-learning's ratio of reaching on 10x10 has its 95% paired interval below zero;
  4. more than half of the comparisons are significantly worse than the original environment;
  5. the claim's contrast the other way round: most Monte Carlo seeds find a correct policy on
     the original 10x10 lake, and at most half do with the reshaped reward and with valid
     actions (a setting where every environment finds one is not reversed, only not as
     claimed).
- **Key number** (larger is more favourable to the claim), by which the most and least
  favourable units are chosen (holding units first, then the key number, NaN last; ties: the
  first in grid order): 1 ``same_path_above_chance`` (the paired rate of one shared path
  minus its chance rate); 2 ``hole_adjacency_margin`` (the comparator's share of path
  cells next to a hole minus SARSA's); 3 ``sarsa_minus_q_10x10``; 4 ``share_improved``;
  5 ``variant_margin`` (the smaller of the reshaped and valid shares of seeds that found a
  correct policy minus the original's).
- **Robustness** (over the units of (a), or of the per-setting claims): ``robust`` when the
  claim holds in at least 75% of them, ``reversed`` when its reversal holds in at least half,
  ``does not hold`` when it holds in none (and is not reversed), ``fragile`` otherwise: where
  it holds in some units and fails in others; None with fewer than 2 units evaluated.
- **Random lakes.** The claims about the 10x10 lake (2, 3 and 5; claim 3 keeps its 4x4 rows)
  are also evaluated with the 10x10 lake replaced by each lake ``<base>-<k>`` of size 10x10
  (from :attr:`Evidence.lakes`, else the ``model`` column, ``lake 10x10``): ``across_lakes``.
  A random lake's rows per algorithm are those of ``results``, else its one setting in
  ``all_results``, else the setting the algorithm has on 10x10 in ``results``, else its best.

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

from .best import best_settings_by_cell
from .claim_checks import CLAIM_CHECKS, NO_DATA, SUPPORTED, Claim, Evidence
from .claim_stats import ANY_ENVIRONMENT, COMPETENT_SHARE, competent
from .reference import claims as reference_claims

__all__ = ["ROBUST", "REVERSED", "FRAGILE", "DOES_NOT_HOLD", "ROBUST_SHARE", "REVERSED_SHARE",
           "CLAIM_COLUMNS", "SettingsGrid", "across_settings", "across_lakes", "random_lakes",
           "add_robustness", "robustness_word", "across_line"]

ROBUST, REVERSED, FRAGILE = "robust", "reversed", "fragile"
DOES_NOT_HOLD = "does not hold"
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
    #: who must be competent for a unit to count: these algorithms on each lake of the unit,
    #: :data:`ANY_ENVIRONMENT` (the unit's one algorithm in one of its environments), or None
    competent: tuple[str, ...] | str | None = None


def _c5_share(claim: Claim, env: str) -> float:
    return float(claim.numbers[env]["share_found_correct"])


_SCOPES = {
    1: _Scope(_THREE, ("4x4",), True, True, False, "same_path_above_chance",
              lambda c: (float(c.numbers["same_path"]["rate"])
                         - float(c.numbers["same_path"]["chance"])),
              lambda c: bool(c.numbers["same_path"]["below_chance"]), competent=_THREE),
    2: _Scope(("sarsa", "q_learning"), ("10x10",), True, True, True, "hole_adjacency_margin",
              lambda c: (float(c.numbers["comparator_hole_adjacency"])
                         - float(c.numbers["sarsa_hole_adjacency"])),
              lambda c: (c.numbers["sarsa_share_correct"] > 0.5
                         and c.numbers["sarsa_hole_adjacency"]
                         > c.numbers["comparator_hole_adjacency"]),
              competent=("sarsa", "q_learning")),
    3: _Scope(_THREE, ("4x4", "10x10"), True, False, True, "sarsa_minus_q_10x10",
              lambda c: float(c.numbers["sarsa_minus_q_10x10"]["mean"]),
              lambda c: c.numbers["sarsa_minus_q_10x10"]["high"] < 0.0,
              {"cell_intervals": False}, ("sarsa", "q_learning")),
    4: _Scope(None, None, False, False, False, "share_improved",
              lambda c: float(c.numbers["share_improved"]),
              lambda c: c.numbers["worse"] > 0.5 * c.numbers["comparisons"],
              competent=ANY_ENVIRONMENT),
    5: _Scope(("mc",), ("10x10",), False, False, True, "variant_margin",
              lambda c: (min(_c5_share(c, "reshaped"), _c5_share(c, "valid"))
                         - _c5_share(c, "original")),
              lambda c: (_c5_share(c, "original") > 0.5 and _c5_share(c, "reshaped") <= 0.5
                         and _c5_share(c, "valid") <= 0.5)),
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


class SettingsGrid:
    """The rows of a grid (one row per run; :attr:`frame` keeps their :data:`CLAIM_COLUMNS`)
    indexed by (lake, algorithm) and setting id, each (lake, algorithm)'s settings in grid
    order (first row first), and each one's best setting. Made once per grid and passed to the
    functions below (``grid=``), which otherwise make their own."""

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
        self.frame = _narrow(frame)
        #: (lake, algorithm) -> its best setting (:func:`~frozenlab.report.best.
        #: best_settings_by_cell`: the rule of :mod:`frozenlab.report.best`, environments
        #: pooled)
        self.best_settings = best_settings_by_cell(frame) if n else {}

    def best(self, lake: str, algorithm: str) -> str:
        """The (lake, algorithm)'s best setting (see :attr:`best_settings`)."""
        return self.best_settings[lake, algorithm]

    def take(self, positions: list[np.ndarray]) -> pd.DataFrame:
        """The rows at these positions (arrays of :attr:`cells`), in that order."""
        return self.frame.iloc[np.concatenate(positions)] if positions else self.frame.iloc[:0]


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


def robustness_word(n: int, holds: int, reversed_: int) -> str | None:
    """The robustness of a claim evaluated in ``n`` units, holding in ``holds`` and reversed in
    ``reversed_`` of them (see the module docstring)."""
    if n < 2:
        return None
    if holds >= ROBUST_SHARE * n:
        return ROBUST
    if reversed_ >= REVERSED_SHARE * n:
        return REVERSED
    if holds == 0:
        return DOES_NOT_HOLD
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
            "robustness": robustness_word(n, holds, reversed_),
            "verdicts": dict(Counter(r["verdict"] for r in records)),
            "most_favourable": public(max(records, key=rank)) if records else None,
            "least_favourable": public(min(records, key=rank)) if records else None}


def _scope_cells(scope: _Scope, grid: SettingsGrid) -> list[tuple[str, str]]:
    """The (lake, algorithm)s a claim names (compared claims: all of them, present or not;
    otherwise those of the grid)."""
    if scope.compares:
        assert scope.lakes is not None and scope.algorithms is not None
        return [(lk, alg) for lk in scope.lakes for alg in scope.algorithms]
    return [cell for cell in grid.cells
            if (scope.lakes is None or cell[0] in scope.lakes)
            and (scope.algorithms is None or cell[1] in scope.algorithms)]


def across_settings(evidence: Evidence, number: int, *, grid: SettingsGrid | None = None
                    ) -> dict | None:
    """Claim ``number`` in every setting of ``evidence.all_results`` (see the module
    docstring): ``{"settings": N evaluated, "holds", "reversed", "robustness", "verdicts",
    "no_data", "unpaired" (compared claims), "most_favourable", "least_favourable"`` (each
    ``{"setting", ["lake", "algorithm",] "verdict", <key number>}``), ``"best_settings"``
    (``{"holds", "reversed", "verdict", <key number>, "settings": [{"lake", "algorithm",
    "setting"}]}``)``}``; None when no (lake, algorithm) it names has two settings."""
    scope, check, text = _claim(number)
    grid = SettingsGrid(evidence.grid) if grid is None else grid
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
    incompetent, checked = 0, True
    for label, positions in units:
        rows = grid.take(positions)
        able = competent(rows, scope.competent)
        checked &= able is not None
        if able is False:
            incompetent += 1
            continue
        claim = _evaluate(check, text, scope, _restricted(evidence, rows))
        if claim is None:
            no_data += 1
        else:
            records.append(_record(claim, scope, label))
    out = _summarise(records, scope, "settings")
    out["no_data"] = no_data
    out["incompetent"] = incompetent if checked and scope.competent is not None else None
    if scope.compares:
        out["unpaired"] = unpaired
    present = [cell for cell in cells if cell in grid.cells]
    chosen = [{"lake": lk, "algorithm": alg, "setting": grid.best(lk, alg)} for lk, alg in present]
    rows = grid.take([grid.cells[c["lake"], c["algorithm"]][c["setting"]] for c in chosen])
    best = _evaluate(check, text, scope, _restricted(evidence, rows))
    if best is None:
        out["best_settings"] = {"holds": None, "reversed": None, "verdict": NO_DATA,
                                scope.key: None, "settings": chosen}
    else:
        out["best_settings"] = {**_record(best, scope, {}), "settings": chosen}
    out["best_settings"]["competent"] = competent(rows, scope.competent)
    return out


def _lake_shape(evidence: Evidence, grid: SettingsGrid, lake: str) -> tuple[int, int] | None:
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


def random_lakes(evidence: Evidence, *, grid: SettingsGrid | None = None) -> dict[str, list[str]]:
    """The random-lake groups of size 10x10 among the grid's lakes: ``{base: [lake, ...]}``
    for lakes named ``<base>-<k>`` (grid order)."""
    grid = SettingsGrid(evidence.grid) if grid is None else grid
    groups: dict[str, list[str]] = {}
    for lake in grid.lakes:
        match = _RANDOM_LAKE.match(lake)
        if match and _lake_shape(evidence, grid, lake) == (10, 10):
            groups.setdefault(match.group("base"), []).append(lake)
    return groups


def _random_lake_rows(evidence: Evidence, grid: SettingsGrid, lake: str, algorithm: str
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


def across_lakes(evidence: Evidence, number: int, *, grid: SettingsGrid | None = None
                 ) -> dict | None:
    """Claim ``number`` with the 10x10 lake replaced by each random 10x10 lake (see the module
    docstring): ``{"lakes": N evaluated, "holds", "reversed", "robustness", "verdicts",
    "no_data", "groups": {base: lakes}, "most_favourable", "least_favourable"`` (each
    ``{"lake", "verdict", <key number>}``)``}``; None when the claim is not about 10x10 or the
    grid has no random 10x10 lake."""
    scope, check, text = _claim(number)
    if not scope.about_10x10:
        return None
    grid = SettingsGrid(evidence.grid) if grid is None else grid
    groups = random_lakes(evidence, grid=grid)
    if not groups:
        return None
    assert scope.lakes is not None and scope.algorithms is not None
    r = evidence.results
    others = [lk for lk in scope.lakes if lk != "10x10"]
    kept = _narrow(r[r["lake"].isin(others).to_numpy()] if others else r.iloc[:0])
    records, no_data, incompetent, checked = [], 0, 0, True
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
        able = competent(rows, scope.competent)
        checked &= able is not None
        if able is False:
            incompetent += 1
            continue
        claim = _evaluate(check, text, scope, _restricted(evidence, rows, lakes, optimal))
        if claim is None:
            no_data += 1
        else:
            records.append(_record(claim, scope, {"lake": lake}))
    out = _summarise(records, scope, "lakes")
    out["no_data"] = no_data
    out["incompetent"] = incompetent if checked and scope.competent is not None else None
    out["groups"] = {base: len(members) for base, members in groups.items()}
    return out


def _claim(number: int) -> tuple[_Scope, Callable[[Evidence, str], Claim], str]:
    texts = reference_claims()
    if number not in _SCOPES or number > len(texts):
        raise ValueError(f"number: expected a claim number from 1 to "
                         f"{min(len(_SCOPES), len(texts))}, got {number!r}")
    return _SCOPES[number], CLAIM_CHECKS[number - 1], texts[number - 1]


def across_line(claim: Claim) -> str:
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
        if s.get("incompetent"):
            extra.append(_incompetent_note(s["incompetent"]))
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
            if lk.get("robustness"):
                text += f" ({lk['robustness']})"
            extra = [f"no data in {lk['no_data']}"] if lk["no_data"] else []
            if lk.get("incompetent"):
                extra.append(_incompetent_note(lk["incompetent"]))
            if extra:
                text += f" [{'; '.join(extra)}]"
        elif lk.get("incompetent"):
            text = f"across random 10x10 lakes: none [{_incompetent_note(lk['incompetent'])}]"
        else:
            text = f"across random 10x10 lakes: no data in any of the {lk['no_data']}"
        out.append(text)
    line = "; ".join(out)
    return line[:1].upper() + line[1:]


def _incompetent_note(n: int) -> str:
    return f"{n} left out: a compared method correct in under {COMPETENT_SHARE:.0%} of seeds"


def add_robustness(claim: Claim, evidence: Evidence, grid: SettingsGrid | None = None) -> Claim:
    """Fill in how ``claim`` (its verdict already taken on ``evidence.results``) fares across the
    settings of ``evidence.all_results`` and across random 10x10 lakes:
    :attr:`Claim.across_settings`, :attr:`Claim.across_lakes`, :attr:`Claim.robustness` and,
    when either is not None, one line of :attr:`Claim.details`. A claim without a scope here (a
    number beyond the five) is returned as it is. Returns ``claim``."""
    if claim.number not in _SCOPES:
        return claim
    grid = SettingsGrid(evidence.grid) if grid is None else grid
    claim.across_settings = across_settings(evidence, claim.number, grid=grid)
    claim.across_lakes = across_lakes(evidence, claim.number, grid=grid)
    if claim.across_settings is not None:
        claim.robustness = claim.across_settings["robustness"]
    if claim.across_settings is not None or claim.across_lakes is not None:
        claim.details.append(across_line(claim))
    return claim
