"""The paired statistics of the claims (:mod:`frozenlab.report.claim_checks`): runs matched seed
k against seed k, the agreement of several methods' final paths against its chance rate, paired
comparisons corrected for multiplicity, and a paired probability of improvement across tasks.

Seeds pair runs: two runs of one (lake, environment) with the same seed are seed k against seed
k (:func:`matched`). Every interval is :mod:`frozenlab.metrics`' seeded percentile bootstrap.

Aggregates across tasks are computed here rather than with ``rliable``: its probability of
improvement (a Mann-Whitney statistic per task) and its stratified bootstrap treat the two
methods' runs as independent samples, resampled apart, which throws away the pairing by seed
that these claims rest on; the paired version is a few lines of numpy.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..metrics import bootstrap_ci, holm, paired_difference
from .columns import flags

__all__ = ["matched", "paired_metric", "path_agreement", "sign_flip_p", "sign_flip_floor",
           "paired_comparisons", "paired_improvement",
           "competent", "EXACT_PAIRS", "ALPHA", "COMPETENT_SHARE", "ANY_ENVIRONMENT"]

#: the family-wise error rate of Holm's correction, and 1 - the intervals' confidence
ALPHA = 0.05
#: the share of its runs in which an algorithm finds a correct policy to count as competent
COMPETENT_SHARE = 0.5
#: :func:`competent`'s ``who`` for a claim about one algorithm's environments (claim 4)
ANY_ENVIRONMENT = "any environment"


def matched(frames: Sequence[pd.DataFrame], on: tuple[str, ...] = ("environment", "seed")
            ) -> tuple[list[tuple], list[np.ndarray]]:
    """The keys (the values of the columns ``on``) that every frame has, in the first frame's
    order, and each frame's row positions at those keys, in that order: the rows of the frames
    matched seed k against seed k. A key that repeats in a frame is matched at its first row.
    Raises ``ValueError`` when a frame lacks a column of ``on``."""
    index: list[dict[tuple, int]] = []
    for i, frame in enumerate(frames):
        missing = [c for c in on if c not in frame.columns]
        if missing:
            raise ValueError(f"frames[{i}]: expected the columns {', '.join(on)}, lacks "
                             f"{', '.join(missing)}")
        keys = zip(*(frame[c].tolist() for c in on), strict=True)
        mine: dict[tuple, int] = {}
        for position, key in enumerate(keys):
            mine.setdefault(tuple(key), position)
        index.append(mine)
    if not index:
        return [], []
    shared = [k for k in index[0] if all(k in mine for mine in index[1:])]
    return shared, [np.array([mine[k] for k in shared], dtype=np.int64) for mine in index]


def paired_metric(a_rows: pd.DataFrame, b_rows: pd.DataFrame, metric: str) -> dict | None:
    """``a_rows`` minus ``b_rows`` on the column ``metric``, matched seed k against seed k in
    each environment (:func:`matched`), by :func:`frozenlab.metrics.paired_difference`
    (``mean``, ``low``, ``high``, ``p``, ``n``); None when either lacks the column (a study
    made before it was stored)."""
    if metric not in a_rows.columns or metric not in b_rows.columns:
        return None
    _, (pa, pb) = matched([a_rows, b_rows])
    va = pd.to_numeric(a_rows[metric], errors="coerce").to_numpy(dtype=float)[pa]
    vb = pd.to_numeric(b_rows[metric], errors="coerce").to_numpy(dtype=float)[pb]
    return paired_difference(va, vb)


def path_agreement(paths: Sequence[Sequence[tuple | None]], strata: Sequence,
                   confidence: float = 1 - ALPHA) -> dict:
    """How often several methods end on one path, paired unit by unit, against chance.

    ``paths[m][i]`` is method m's final path in unit i (a tuple of states, or None for a path
    that does not reach the goal, which agrees with nothing); ``strata[i]`` is unit i's stratum
    (its environment). Returns:

    - ``rate``: the share of units where every method has the same path (not None), with
      ``low`` and ``high``, its bootstrap interval (units resampled);
    - ``chance``: the share expected if each method's paths were re-paired at random within
      each stratum: per stratum, ``sum over paths P of prod over methods of (share of the
      method's units on P)``, the chance that one independent draw from each method's own
      distribution of paths coincides, averaged over the units;
    - ``above_chance`` (``low > chance``, or every unit agrees: a rate of 1 cannot be beaten by
      chance), ``below_chance`` (``high < chance``), ``units``.

    All NaN (and both flags False) with no unit. Raises ``ValueError`` when the methods' units
    or the strata differ in number."""
    if not paths:
        raise ValueError("paths: expected the paths of at least one method, got none")
    n = len(strata)
    if any(len(p) != n for p in paths):
        raise ValueError(f"paths: expected {n} units per method (one per stratum entry), got "
                         f"{[len(p) for p in paths]}")
    if n == 0:
        return {"rate": math.nan, "low": math.nan, "high": math.nan, "chance": math.nan,
                "above_chance": False, "below_chance": False, "units": 0}
    same = np.array([units[0] is not None and all(u == units[0] for u in units[1:])
                     for units in zip(*paths, strict=True)], dtype=float)
    rate, low, high = bootstrap_ci(same, confidence)
    strata_list = list(strata)
    chance = 0.0
    for stratum, size in Counter(strata_list).items():
        mine = [i for i, s in enumerate(strata_list) if s == stratum]
        shares = [Counter(p[i] for i in mine) for p in paths]
        common = set.intersection(*(set(c) for c in shares)) - {None}
        chance += size * sum(math.prod(c[path] / size for c in shares) for path in common)
    chance /= n
    return {"rate": rate, "low": low, "high": high, "chance": chance,
            "above_chance": bool(low > chance or rate == 1.0),
            "below_chance": bool(high < chance), "units": n}


#: up to this many pairs :func:`sign_flip_p` enumerates every sign pattern
EXACT_PAIRS = 12


def sign_flip_p(d, n_flips: int = 9999, seed: int = 0) -> float:
    """The two-sided p-value of the paired randomization test of "no difference" (Fisher's
    sign-flip test, :func:`scipy.stats.permutation_test` with ``permutation_type="samples"``):
    the share of sign patterns ``s`` under which ``|mean(s * d)| >= |mean(d)|`` (up to
    floating-point rounding), over all ``2**n`` patterns for up to :data:`EXACT_PAIRS` pairs,
    else ``(1 + hits) / (1 + n_flips)`` over ``n_flips`` random ones (seeded). Unlike a
    bootstrap p-value it cannot be 0: with 4 pairs the smallest is 2/16 = 0.125. NaN entries
    dropped; NaN with none."""
    d = np.asarray(d, dtype=float).ravel()
    d = d[np.isfinite(d)]
    if d.size == 0:
        return math.nan
    if d.size <= EXACT_PAIRS:
        signs = 1 - 2 * ((np.arange(2 ** d.size)[:, None] >> np.arange(d.size)) & 1)
        extra = 0
    else:
        signs = np.random.default_rng(seed).choice([-1, 1], size=(n_flips, d.size))
        extra = 1
    observed = abs(float(d.mean()))
    flipped = np.abs(signs @ d) / d.size
    hits = int(np.sum(flipped >= observed - 1e-12 * max(1.0, observed)))
    return (hits + extra) / (len(signs) + extra)


def sign_flip_floor(n: int, n_flips: int = 9999) -> float:
    """The smallest p-value :func:`sign_flip_p` can give with ``n`` pairs: ``2 / 2**n`` when it
    enumerates them (the pattern itself and its mirror), ``1 / (1 + n_flips)`` otherwise; 1
    with none."""
    if n < 1:
        return 1.0
    return 2.0 / 2 ** n if n <= EXACT_PAIRS else 1.0 / (1 + n_flips)


def paired_comparisons(cases: Sequence[dict], alpha: float = ALPHA) -> list[dict]:
    """Paired comparisons, corrected together for multiplicity by Holm's method.

    Each case is a dict with ``a`` and ``b`` (paired values, seed k against seed k: the same
    length) and ``better`` (+1 when a larger value is better, -1 when a smaller one is) and any
    other keys, kept. Returns each case without ``a`` and ``b``, with ``mean``, ``low``,
    ``high`` and ``n`` of :func:`frozenlab.metrics.paired_difference` (``a - b``, its paired
    bootstrap interval; its p-value as ``p_bootstrap``), ``p`` the sign-flip test's
    (:func:`sign_flip_p`: the bootstrap's p-value is 0 whenever every difference has one sign,
    which with 4 seeds happens by chance one time in 8), ``p_holm`` (``p`` Holm-adjusted over
    all the cases) and ``outcome``: ``improved`` or ``worse`` when the adjusted p-value is
    below ``alpha`` (by the sign of the mean times ``better``), else ``not significant``
    (``no data`` without a pair). Raises ``ValueError`` for a ``better`` other than +1 or
    -1."""
    out = []
    for i, case in enumerate(cases):
        if case.get("better") not in (1, -1):
            raise ValueError(f"cases[{i}].better: expected +1 or -1, got {case.get('better')!r}")
        diff = paired_difference(case["a"], case["b"], 1 - alpha)
        diff["p_bootstrap"] = diff.pop("p")
        a, b = (np.asarray(case[k], dtype=float).ravel() for k in ("a", "b"))
        diff["p"] = sign_flip_p(a - b)
        out.append({**{k: v for k, v in case.items() if k not in ("a", "b")}, **diff})
    adjusted, rejected = holm([c["p"] for c in out], alpha)
    for c, p, significant in zip(out, adjusted, rejected, strict=True):
        c["p_holm"] = p
        if c["n"] == 0:
            c["outcome"] = "no data"
        elif significant:
            c["outcome"] = "improved" if c["mean"] * c["better"] > 0 else "worse"
        else:
            c["outcome"] = "not significant"
    return out


def paired_improvement(cases: Sequence[dict], confidence: float = 1 - ALPHA,
                       n_boot: int = 4000, seed: int = 0) -> dict:
    """The paired probability of improvement across tasks: in each case (``a``, ``b``,
    ``better`` as in :func:`paired_comparisons`), the share of seed pairs where ``a`` is better
    than ``b`` (a tie counts one half; pairs with a NaN dropped), averaged over the cases that
    have a pair, and its stratified bootstrap interval (each case's pairs resampled within the
    case, seeded). Returns ``mean``, ``low``, ``high`` and ``tasks``; all NaN with no case."""
    tails = ((1 - confidence) / 2, 1 - (1 - confidence) / 2)
    rng = np.random.default_rng(seed)
    wins, boots = [], []
    for case in cases:
        a = np.asarray(case["a"], dtype=float).ravel()
        b = np.asarray(case["b"], dtype=float).ravel()
        ok = np.isfinite(a) & np.isfinite(b)
        d = (a[ok] - b[ok]) * case["better"]
        if d.size == 0:
            continue
        score = np.where(d > 0, 1.0, np.where(d == 0, 0.5, 0.0))
        wins.append(float(score.mean()))
        boots.append(score[rng.integers(0, d.size, size=(n_boot, d.size))].mean(axis=1))
    if not wins:
        return {"mean": math.nan, "low": math.nan, "high": math.nan, "tasks": 0}
    low, high = np.quantile(np.mean(boots, axis=0), tails)
    return {"mean": float(np.mean(wins)), "low": float(low), "high": float(high),
            "tasks": len(wins)}


def competent(frame: pd.DataFrame, who: tuple[str, ...] | str | None) -> bool | None:
    """Whether the runs of ``frame`` (one unit of a claim across settings) are competent: each
    algorithm of ``who`` finds a correct policy (``found_correct``) in at least
    :data:`COMPETENT_SHARE` of its runs on each lake of ``frame`` (its environments pooled; an
    algorithm without runs there is not judged), or, for ``who`` :data:`ANY_ENVIRONMENT`, the
    frame's algorithm does in at least one of its environments. True when ``who`` is None;
    None (not checked) when ``frame`` has no ``found_correct`` column."""
    if who is None:
        return True
    if "found_correct" not in frame.columns:
        return None
    found = flags(frame["found_correct"])
    if who == ANY_ENVIRONMENT:
        envs = frame["environment"].astype(str).to_numpy()
        return any(found[envs == e].mean() >= COMPETENT_SHARE for e in set(envs.tolist()))
    if isinstance(who, str):
        raise ValueError(f"who: expected algorithm names, {ANY_ENVIRONMENT!r} or None, got "
                         f"{who!r}")
    lakes = frame["lake"].astype(str).to_numpy()
    algorithms = frame["algorithm"].astype(str).to_numpy()
    for lake in set(lakes.tolist()):
        for algorithm in who:
            mine = found[(lakes == lake) & (algorithms == algorithm)]
            if mine.size and mine.mean() < COMPETENT_SHARE:
                return False
    return True
