"""The reading of Tables 1-6 in sentences, every number filled from the tidy table
(:func:`frozenlab.report.table_data.build_tables`, or tables.csv read back), so that it cannot
go stale: how far the ratios the report's numbers miss lie from ours, how the readings of the
episode number compare on the same runs, which final path lengths occur, where episodes are
cut and which cells cannot be compared. The README and the report print it under the
headline (:func:`frozenlab.report.tables.headline`), which it does not repeat.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..algorithms import LABELS
from .calibration_file import kept_calibration, not_comparable
from .columns import ordered
from .reference import ALGORITHMS, ENVIRONMENTS, LAKES, ROW_LABELS
from .table_data import OLD_READING, RATIOS, READINGS, parse_value_counts, within_value

__all__ = ["NEAR_POINTS", "FAR_POINTS", "reading"]

#: A ratio the report gives that lies outside our single runs is *near* when it is within
#: this many percentage points of our mean, *far* when it is this many or more off.
NEAR_POINTS, FAR_POINTS = 2.0, 4.0


def _and(items: list[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _where(row: dict) -> str:
    return (f"{LABELS.get(row['algorithm'], row['algorithm'])} on {row['lake']}, "
            f"{ROW_LABELS.get(row['environment'], row['environment'])}")


def _flag(row: dict, column: str) -> bool | None:
    return within_value(row.get(column), column)


def _targets(tables: pd.DataFrame) -> list[dict]:
    """The rows that carry one of the report's numbers (``report_trivial`` True or False)."""
    return [r for r in tables.to_dict("records") if _flag(r, "report_trivial") is not None]


def _ratio_sentence(targets: list[dict]) -> str:
    """How many of the report's ratios lie within our single runs, how many are not
    comparable, and how far the others miss our mean."""
    ratios = [r for r in targets if r["metric"] in RATIOS]
    if not ratios:
        return ""
    lost = [r for r in ratios if _flag(r, "report_comparable") is False]
    kept = [r for r in ratios if _flag(r, "report_comparable") is not False]
    inside = [r for r in kept if _flag(r, "report_within_runs") is True]
    outside = [r for r in kept if _flag(r, "report_within_runs") is False]
    text = (f"Of the report's {len(ratios)} ratios, {len(inside)} lie within the middle 95% "
            "of our single runs")
    if lost:
        text += f", {len(lost)} are not comparable"
    text += f" and {len(outside)} lie outside"
    if not outside:
        return text + "."
    off = np.array([100 * abs(float(r["mean"]) - float(r["report"])) for r in outside])
    near, far = int(np.sum(off < NEAR_POINTS)), int(np.sum(off >= FAR_POINTS))
    worst = outside[int(np.argmax(off))]
    return (f"{text}: {near} of those within {NEAR_POINTS:g} points of our mean, {far} off by "
            f"{FAR_POINTS:g} points or more, the largest by {off.max():.1f} points "
            f"({_where(worst)}, {worst['label']}: ours {100 * float(worst['mean']):.1f}%, the "
            f"report's {100 * float(worst['report']):.4g}%).")


def _readings_sentences(tables: pd.DataFrame, targets: list[dict]) -> list[str]:
    """The report's episode numbers against the plateau reading, and the readings of the same
    runs against each other (ratios of the row means)."""
    numbers = [r for r in targets if r["metric"] in (READINGS[0], OLD_READING)]
    if not numbers:
        return []
    label = numbers[0]["label"]
    lost = sum(_flag(r, "report_comparable") is False for r in numbers)
    inside = sum(_flag(r, "report_comparable") is not False
                 and _flag(r, "report_within_runs") is True for r in numbers)
    shipped = (tables.attrs.get("target") or {"shipped": True}).get("shipped", True)
    whose = "The report's" if shipped else "The target's"
    read = ", read off its training plots," if shipped else ""
    text = (f"{whose} {len(numbers)} episode numbers{read} are compared with {label}: "
            f"{inside} of {len(numbers)} lie within our single runs")
    out = [text + (f", {lost} are not comparable." if lost else ".")]
    means: dict[tuple, dict[str, float]] = {}
    for r in tables[tables["metric"].isin(READINGS)].to_dict("records"):
        means.setdefault((r["table"], r["environment"]), {})[r["metric"]] = float(r["mean"])
    episode = numbers[0]["metric"]
    keys = (episode, "first_correct", "episodes_to_correct")
    rows = [[m.get(k, math.nan) for k in keys] for m in means.values()]
    onset, first, end = np.array(rows, dtype=float).reshape(-1, 3).T
    ok = np.isfinite(onset) & np.isfinite(first) & np.isfinite(end) & (first > 0)
    if ok.any():
        a, b = onset[ok] / first[ok], end[ok] / first[ok]
        out.append(f"The readings differ on the same runs: in the {int(ok.sum())} rows where "
                   f"our seeds have all three, the mean {label} is {a.min():.1f} to "
                   f"{a.max():.1f} times the mean first correct greedy policy, and the mean "
                   f"correct to the end {b.min():.1f} to {b.max():.1f} times it.")
    spans = [(means.get((r["table"], r["environment"]), {}), float(r["report"]))
             for r in numbers if math.isfinite(float(r["report"]))]
    spans = [(m[keys[1]], m[keys[2]], v) for m, v in spans
             if math.isfinite(m.get(keys[1], math.nan))
             and math.isfinite(m.get(keys[2], math.nan))]
    if spans:
        between = sum(low <= v <= high for low, high, v in spans)
        out.append("The report's episode number lies between our mean first correct greedy "
                   f"policy and our mean correct to the end in {between} of the {len(spans)} "
                   "rows where it and both means are numbers.")
    return out


def _paths_sentences(tables: pd.DataFrame) -> list[str]:
    """Which final greedy path lengths our seeds end on, per (lake, algorithm): one sentence
    per lake whose methods all end on one length, else one per method."""
    rows = tables[tables["metric"] == "final_path_length"]
    out = []
    for lake in ordered(rows["lake"], LAKES):
        per_alg: dict[str, list[tuple[str, dict[float, int]]]] = {}
        at_lake = rows[rows["lake"] == lake]
        for alg in ordered(at_lake["algorithm"], ALGORITHMS):
            here = at_lake[at_lake["algorithm"] == alg]
            envs = ordered(here["environment"], ENVIRONMENTS)
            per_alg[alg] = [(env, parse_value_counts(
                here.loc[here["environment"] == env, "value_counts"].iloc[0])) for env in envs]
        seen = {v for pairs in per_alg.values() for _, c in pairs for v in c}
        names = [LABELS.get(a, a) for a, pairs in per_alg.items() if any(c for _, c in pairs)]
        if not seen:
            continue
        if len(seen) == 1:
            out.append(f"On the {lake} lake every seed of {_and(names)} whose final greedy "
                       f"policy reaches the goal ends on a {next(iter(seen)):g}-move path.")
            continue
        for alg, pairs in per_alg.items():
            lengths = {v for _, c in pairs for v in c}
            if not lengths:
                continue
            detail = "; ".join(
                f"{ROW_LABELS.get(env, env)}: " + ", ".join(
                    f"{v:g} in {n} seed{'s' if n != 1 else ''}" for v, n in sorted(c.items()))
                for env, c in pairs if c)
            ends = [f"{v:g}-" for v in sorted(lengths)[:-1]] + [f"{max(lengths):g}-move"]
            out.append(f"{LABELS.get(alg, alg)}'s {lake} runs end on {_and(ends)} paths "
                       f"({detail}).")
    return out


def _percent(share: float) -> str:
    """A share as a percentage: one decimal, or two significant digits below 0.1%."""
    return f"{100 * share:.1f}%" if share >= 0.001 else f"{100 * share:.2g}%"


def _cut_sentence(tables: pd.DataFrame) -> str:
    """In how many rows episodes are cut, the most, and what the falling is compared with."""
    cut = tables[tables["metric"] == "ratio_timeout"]
    shares = pd.to_numeric(cut["mean"], errors="coerce").to_numpy(dtype=float)
    hit = np.isfinite(shares) & (shares > 0)
    if not hit.any():
        return ""
    worst = cut.iloc[int(np.nanargmax(np.where(hit, shares, -1.0)))].to_dict()
    return (f"Episodes are cut in {int(hit.sum())} of the {len(cut)} rows (up to "
            f"{_percent(float(worst['mean']))} of a row's episodes, {_where(worst)}); in their "
            "tables the report's ratio of falling is compared with our falling + cut.")


def _comparable_sentences(targets: list[dict], calibration: dict | None) -> list[str]:
    """Which (lake, algorithm) pairs cannot be compared (and why), and which cells lack data."""
    reasons = not_comparable(calibration)
    out = []
    lost = [r for r in targets if _flag(r, "report_comparable") is False
            and _flag(r, "has_data") is not False]
    for lake, alg in dict.fromkeys((r["lake"], r["algorithm"]) for r in lost):
        n = sum(r["lake"] == lake and r["algorithm"] == alg for r in lost)
        why = reasons.get((lake, alg), "the calibration marks it so")
        out.append(f"{LABELS.get(alg, alg)} on {lake} is not comparable with the report "
                   f"({why}): its {n} numbers count as not matched.")
    missing = [r for r in targets if _flag(r, "has_data") is False]
    if missing:
        names = _and(list(dict.fromkeys(str(r["label"]) for r in missing)))
        out.append(f"{len(missing)} of the report's numbers have no data here ({names}: runs "
                   "made before it was defined) and count as not matched.")
    return out


def _unseen_sentence(targets: list[dict], calibration: dict | None) -> str:
    """The informative numbers that were within the chosen settings' single runs on the seeds
    that chose them (the calibration's cells) and are not on this study's seeds, which the fit
    never saw."""
    if not calibration:
        return ""
    fit: dict[tuple[str, str, str, str], bool] = {}
    for choice in calibration.get("choices", []):
        for cell in choice.get("cells") or []:
            for key, entry in (cell.get("ours") or {}).items():
                if isinstance(entry, dict) and "within_runs" in entry:
                    fit[choice["algorithm"], choice["lake"], cell["environment"],
                        key.replace("ratio_falling", "falling")] = bool(entry["within_runs"])
    within_then = lost = 0
    names: list[str] = []
    for r in targets:
        if _flag(r, "report_trivial") is not False:
            continue
        metric = "falling" if str(r["metric"]).startswith("ratio_falling") else r["metric"]
        if not fit.get((r["algorithm"], r["lake"], r["environment"], metric)):
            continue
        within_then += 1
        if _flag(r, "report_within_runs") is False:
            lost += 1
            names.append(f"{_where(r)}, {r['label']}")
    if not within_then:
        return ""
    seeds = (calibration.get("study") or {}).get("seeds") or []
    where = f" {min(seeds)}–{max(seeds)}" if seeds else ""
    text = (f"Of the {within_then} informative numbers within the chosen settings' single runs "
            f"on the seeds that chose them (the sweep's{where}), {lost} are not within them on "
            "these seeds, which the fit never saw")
    return text + (f": {_and(names)}." if names else ".")


def reading(tables: pd.DataFrame, calibration: dict | None = None) -> list[str]:
    """The honest reading of ``tables`` (:func:`~frozenlab.report.table_data.build_tables`,
    or tables.csv read back) as sentences, every number from the table:

    - the report's ratios: how many lie within our single runs, how many are not comparable,
      and of those outside, how many are within :data:`NEAR_POINTS` points of our mean, how
      many :data:`FAR_POINTS` or more off, and the largest miss (percentage points between
      the report's number and our mean, where it is compared: falling + cut where episodes
      are cut);
    - the episode numbers against the stable reading, the spread of the three readings on
      the same runs (ratios of the row means) and in how many rows the report's number lies
      between our first correct and correct to the end;
    - the final path lengths our seeds end on (``value_counts``), per lake or per (lake,
      algorithm) and environment;
    - where episodes are cut, and the (lake, algorithm) pairs that cannot be compared, with
      the reason from ``calibration`` (default: the one kept with ``tables``);
    - with a calibration, the numbers within the chosen settings' single runs on the seeds
      that chose them but not on the study's own seeds.

    Empty when no table is in the report."""
    if not isinstance(tables, pd.DataFrame):
        raise ValueError(f"tables: expected a pandas DataFrame, got {type(tables).__name__}")
    missing = [c for c in ("table", "algorithm", "lake", "environment", "metric", "label",
                           "mean", "report", "report_trivial", "report_comparable",
                           "report_within_runs", "has_data", "value_counts")
               if c not in tables.columns]
    if missing:
        raise ValueError(f"tables: missing the column(s) {', '.join(missing)} (make it with "
                         "build_tables)")
    if calibration is None:
        calibration = kept_calibration(tables)
    targets = _targets(tables)
    if not targets:
        return []
    out = [_ratio_sentence(targets), *_readings_sentences(tables, targets),
           *_paths_sentences(tables), _cut_sentence(tables),
           *_comparable_sentences(targets, calibration), _unseen_sentence(targets, calibration)]
    return [s for s in out if s]
