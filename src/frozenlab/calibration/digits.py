"""The training lengths the report's printed digits allow (issue 26's "digits function").

A row of the report prints its ratio of reaching and its ratio of falling from one run of N
episodes: k_reach / N and k_fall / N, with k_fall = N - k_reach - k_cut (k_cut = 0 under the
report's protocol, where an episode ends only at the goal or in a hole). Each is printed as a
percentage by one rule, rounding (half up) or truncation, to D decimals, and the report strips
trailing zeros ("85.6%" may be 85.60%): the D shown is a lower bound of the true D.

For a candidate N the likelihood of a row is the share of the N + 1 values of k_reach (a flat
prior) that print as the row does, with k_cut = 0, summed over the true D with the prior
:data:`DECIMALS_PRIOR` (the shown D with weight 1, each further stripped zero half the weight
before it, up to three). A row that no k prints as shown with k_cut = 0 needs cut episodes:
it is reported, not hidden, and then scored with the smallest k_cut that allows it, at a prior
cost of :data:`CUT_PRIOR` (a hidden step limit weighs against the report's protocol).

The rows of one lake and one family of learners (TD: SARSA and Q-learning; Monte Carlo) share
one N. Integers only: a printed value V at D decimals of a percentage is the k with
``V·N <= 100·10^D·k < (V + 1)·N`` under truncation and ``(2V - 1)·N <= 2·100·10^D·k <
(2V + 1)·N`` under rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..calibration_target import EPISODE_NUMBER, Target

__all__ = ["RULES", "DECIMALS_PRIOR", "CUT_PRIOR", "LENGTHS", "FAMILIES", "shown",
           "k_range", "row_likelihood", "Lengths", "training_lengths"]

RULES = ("truncation", "rounding")
#: Prior weight of the true decimals being the shown ones plus j, for j = 0, 1, 2, 3.
DECIMALS_PRIOR = (1.0, 0.5, 0.25, 0.125)
#: Prior odds of a row with cut episodes against one without (the report's protocol).
CUT_PRIOR = 0.01
#: The candidate training lengths: multiples of 100 from 500 to 500,000.
LENGTHS = np.arange(500, 500_001, 100, dtype=np.int64)
#: The families of learners that share a training length on a lake.
FAMILIES = {"td": ("sarsa", "q_learning", "expected_sarsa", "double_q"), "mc": ("mc",)}


def shown(share: float) -> tuple[int, int]:
    """A printed share as the integer of its percentage and its decimals: 0.83518 → (83518, 3),
    0.856 → (856, 1), 1.0 → (100, 0)."""
    text = f"{round(100 * float(share), 6):.6f}".rstrip("0").rstrip(".")
    whole, _, frac = text.partition(".")
    return int(whole + frac), len(frac)


def k_range(value: int, decimals: int, n: np.ndarray, rule: str) -> tuple[np.ndarray, np.ndarray]:
    """The counts k (of n) that print as ``value`` at ``decimals`` decimals of a percentage by
    ``rule``: ``[low, high]`` per n (empty where low > high)."""
    scale = 100 * 10 ** decimals
    if rule == "truncation":
        low = -((-value * n) // scale)                       # ceil(V n / scale)
        high = ((value + 1) * n - 1) // scale                # 100 10^D k < (V + 1) n
    elif rule == "rounding":
        low = -((-(2 * value - 1) * n) // (2 * scale))
        high = ((2 * value + 1) * n - 1) // (2 * scale)
    else:
        raise ValueError(f"rule: expected one of {', '.join(RULES)}, got {rule!r}")
    return np.maximum(low, 0), np.minimum(high, n)


def row_likelihood(reach: float, fall: float, n: np.ndarray, rule: str
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The likelihood of a printed row (``reach``, ``fall``: the shares as the report prints
    them) for each training length of ``n``, and the smallest number of cut episodes it needs
    there (0 where k_cut = 0 prints it; -1 where nothing does)."""
    n = np.asarray(n, dtype=np.int64)
    (rv, rd), (fv, fd) = shown(reach), shown(fall)
    total = np.zeros(n.shape)
    need_cut = np.full(n.shape, -1, dtype=np.int64)
    for j, weight in enumerate(DECIMALS_PRIOR):
        r_low, r_high = k_range(rv * 10 ** j, rd + j, n, rule)
        f_low, f_high = k_range(fv * 10 ** j, fd + j, n, rule)
        # k_cut = 0: k_fall = n - k_reach, so k_reach also lies in [n - f_high, n - f_low]
        exact = np.maximum(np.minimum(r_high, n - f_low) - np.maximum(r_low, n - f_high) + 1, 0)
        total += weight * exact / (n + 1)
        # else cut episodes: some k_reach + k_fall < n, at the prior cost of a hidden limit
        r_count = np.maximum(r_high - r_low + 1, 0)
        f_count = np.maximum(f_high - f_low + 1, 0)
        cuttable = (exact == 0) & (r_count > 0) & (f_count > 0) & (r_low + f_low <= n)
        total += np.where(cuttable, CUT_PRIOR * weight * r_count * f_count / (n + 1) ** 2, 0.0)
        cut = np.where(exact > 0, 0, np.where(cuttable, np.maximum(n - r_high - f_high, 1), -1))
        need_cut = np.where((need_cut < 0) | ((cut >= 0) & (cut < need_cut)), cut, need_cut)
    return total / sum(DECIMALS_PRIOR), need_cut


@dataclass(frozen=True)
class Lengths:
    """What the digits say of one lake and family's training length. Bayes factors are given
    as log10 (None: the other N cannot print the rows at all)."""

    lake: str
    family: str
    rows: list[str]                 # "algorithm environment" of the rows used
    rule: str                       # the print rule the likelihood is of
    best: int                       # the most likely N
    runner_up: int                  # the next most likely N
    log10_bf_runner_up: float | None  # best against the runner-up
    bound: int                      # the largest episode number of the rows (N >= it)
    fitted: int | None              # the fit's N, if given
    log10_bf_fitted: float | None   # best against the fit's N
    cut_rows: list[str]             # rows that need cut episodes at the best N

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _log10_ratio(a: float, b: float) -> float | None:
    return None if not math.isfinite(b) else float((a - b) / math.log(10))


def _family(algorithm: str) -> str | None:
    return next((f for f, members in FAMILIES.items() if algorithm in members), None)


def training_lengths(target: Target, lengths: np.ndarray = LENGTHS,
                     fitted: dict[tuple[str, str], int] | None = None) -> dict:
    """For each (lake, family) of ``target``: the print rule the tables support (the Bayes
    factor of truncation against rounding over every row), and under it the best N, its Bayes
    factor against the runner-up and against the fit's N (``fitted[(lake, family)]``), the
    bound the episode numbers set (candidates below it are out), and the rows needing cuts.
    Returns ``{"rule", "log10_rule_bayes_factor", "lengths": [Lengths.to_dict(), ...]}``."""
    groups: dict[tuple[str, str], list[tuple[str, dict]]] = {}
    for algorithm, lakes in target.tables.items():
        family = _family(algorithm)
        if family is None:
            continue
        for lake, envs in lakes.items():
            for env, row in envs.items():
                groups.setdefault((lake, family), []).append((f"{algorithm} {env}", row))
    lengths = np.asarray(lengths, dtype=np.int64)
    log_evidence: dict[str, float] = dict.fromkeys(RULES, 0.0)
    per_rule: dict[str, dict] = {rule: {} for rule in RULES}
    for key, rows in groups.items():
        numbers = [row.get(EPISODE_NUMBER) for _, row in rows]
        bound = max([int(v) for v in numbers if v is not None and not math.isnan(v)] or [0])
        allowed = lengths >= bound
        for rule in RULES:
            logl = np.zeros(lengths.shape)
            cuts = []
            for _name, row in rows:
                like, cut = row_likelihood(row["ratio_reaching"], row["ratio_falling"],
                                           lengths, rule)
                logl += np.log(np.maximum(like, 1e-300))
                cuts.append(cut)
            logl = np.where(allowed, logl, -np.inf)
            per_rule[rule][key] = (logl, cuts, bound)
            # the rule's evidence: the likelihood averaged over the allowed lengths
            finite = logl[np.isfinite(logl)]
            if finite.size:
                top = finite.max()
                log_evidence[rule] += top + math.log(np.mean(np.exp(finite - top)))
    rule = max(RULES, key=lambda r: log_evidence[r])
    other = next(r for r in RULES if r != rule)
    out = []
    for (lake, family), rows in groups.items():
        logl, cuts, bound = per_rule[rule][(lake, family)]
        order = np.argsort(-logl, kind="stable")
        best, second = int(lengths[order[0]]), int(lengths[order[1]])
        fit = None if fitted is None else fitted.get((lake, family))
        bf_fit = None
        if fit is not None and fit in set(lengths.tolist()):
            bf_fit = _log10_ratio(logl[order[0]], logl[int(np.flatnonzero(lengths == fit)[0])])
        at_best = int(order[0])
        out.append(Lengths(
            lake, family, [name for name, _ in rows], rule, best, second,
            _log10_ratio(logl[order[0]], logl[order[1]]), bound, fit, bf_fit,
            [name for (name, _), cut in zip(rows, cuts, strict=True) if cut[at_best] != 0],
        ).to_dict())
    return {"rule": rule,
            "log10_rule_bayes_factor": _log10_ratio(log_evidence[rule], log_evidence[other]),
            "lengths": out}
