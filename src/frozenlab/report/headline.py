"""The report's headline section: the count of the target's numbers within our single runs,
with its null (:func:`frozenlab.calibration.headline.headline`), as the sentence that opens the
tables, a section listing every number with its marks (its data is ``measurements.json``'s
``headline``), and the rank histogram of the numbers' PITs."""

from __future__ import annotations

import math

import pandas as pd

from ..algorithms import LABELS
from ..calibration.headline import GRAINS, VACUOUS_SHARE, headline, sentence
from ..calibration_target import EPISODE_NUMBER, Target
from .plan import PlannedFigure
from .reference import ROW_LABELS
from .sections import Section, Table

__all__ = ["SECTION", "headline_section", "secondary_line", "pit_figure"]

SECTION = "The headline and its null"
_METRIC = {"ratio_reaching": "reaching", EPISODE_NUMBER: "episode number",
           "final_path_length": "length"}


def _baseline(calibration: dict | None) -> dict | None:
    """The calibration's baseline and ceiling, named for where they were counted."""
    head = None if calibration is None else calibration.get("headline")
    if not head:
        return None
    seeds = (calibration or {}).get("study", {}).get("seeds")
    return {"baseline": head.get("baseline"), "ceiling": head.get("ceiling"),
            "numbers": head.get("informative"),
            "in_sample": True,
            "where": (f"the calibration sweep's seeds {seeds}: in-sample (the ceiling is the "
                      "best setting on the seeds that chose it), over the numbers counted "
                      "before this headline (reaching and falling apart, the episode number "
                      "read as episodes_to_stable); not on this headline's footing until the "
                      "refit recounts them")}


def _show(value, metric: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "never"
    if metric.startswith("ratio"):
        return f"{100 * value:.4g}%"
    return f"{value:,.0f}"


def headline_section(results: pd.DataFrame, target: Target | None,
                     calibration: dict | None = None) -> Section | None:
    """The section, or None without a target or a number to compare."""
    if target is None:
        return None
    h = headline(results, target, baseline=_baseline(calibration))
    if not h["per_number"]:
        return None
    null, uniform = h["null_within_runs"], h["pit"]["uniformity"]
    grains = "; ".join(f"to the nearest {g}: {h['null_within_runs']['grains'][str(g)]['mean']:.1f}"
                       for g in GRAINS)
    text = [
        sentence(h),
        "Each number is counted once: the ratio of falling is the ratio of reaching's "
        "complement (ours: falling + cut), so only reaching is counted; an episode length "
        "equal to the shortest path is trivial (any converged policy gives it) and set apart; "
        "an episode number past our training length is untestable and set apart, never a "
        "miss. Free: a match that a setting learning nothing also gets (reaching 0, never). "
        f"Vacuous: a match whose middle 95% spans over {100 * VACUOUS_SHARE:.0f}% of what the "
        "number can be (of training, for an episode number).",
        "The null: "
        f"{null['draws']:,} pseudo-reports, in each of which every row of the report "
        "independently takes one of our seeds (all its numbers together), printed as the "
        "report prints that number (its decimals, truncated; an episode number to the nearest "
        f"{null['grain']}), and is counted against our other seeds by the same code. Its "
        f"count: mean {null['mean']:.1f}, 95% of draws {null['low']:.0f} to "
        f"{null['high']:.0f}, p = {null['p_value']:.4f} for a count as low as the report's "
        f"(episode numbers printed {grains}).",
        "The PIT of a number is its mid-rank among our seeds (0 below all, 1 above all); "
        "under the null the PITs are uniform. "
        + ("" if uniform["statistic"] is None else
           f"{uniform['test']}: statistic {uniform['statistic']:.2f}, p = "
           f"{uniform['p_value']:.4f} over {uniform['numbers']} numbers; the rank histogram "
           "(figure) shows which way they miss."),
    ]
    head = ["row", "number", "report", "our middle 95%", "width", "PIT", "within runs",
            "inside CI", "marks"]
    rows = []
    for r in h["per_number"]:
        metric = r["metric"]
        span = ("—" if r["low"] is None else
                f"{_show(r['low'], metric)} to {_show(r['high'], metric)}")
        width = "—" if r["width"] is None else _show(r["width"], metric)
        marks = [m for m in ("free", "vacuous", "untestable", "trivial") if r[m]]
        rows.append([f"{LABELS.get(r['algorithm'], r['algorithm'])} {r['lake']}, "
                     f"{ROW_LABELS.get(r['environment'], r['environment'])}",
                     _METRIC[metric], _show(r["report"], metric), span, width,
                     f"{r['pit']:.2f}", "✓" if r["within_runs"] else "✗",
                     "✓" if r["inside_ci"] else "✗", ", ".join(marks)])
    base = h["baseline"]
    if base:
        text.append(f"The calibration's baseline (a grid setting drawn at random: median "
                    f"{base['baseline']['median']:g} of {base['numbers']}) and ceiling "
                    f"({base['ceiling']} of {base['numbers']}) were counted on "
                    f"{base['where']}.")
    return Section(SECTION, "headline", [*text, Table("", head, rows)], data=h)


def secondary_line(h: dict) -> str:
    """The lines under the headline: inside our intervals (never the headline: a single run is
    not expected to equal our mean), and the trivial numbers."""
    ci = h["null_inside_ci"]
    return (f"Inside our 95% intervals of the mean: {h['inside_ci']} of "
            f"{h['numbers']['testable']} (a test of \"the report equals our mean\", which single "
            f"runs of ours pass {ci['mean']:.1f} times on average, {ci['low']:.0f} to "
            f"{ci['high']:.0f}). Apart, the {h['numbers']['trivial']} trivial numbers: "
            f"{h['trivial_within_runs']} within our single runs.")


def pit_figure(h: dict, submit) -> PlannedFigure:
    """The rank histogram of the PITs, handed to the workers."""
    fig = PlannedFigure(SECTION, "Rank histogram of the report's numbers among our seeds",
                        "figures/pit_histogram.png",
                        caption="Where each informative, testable report number falls among "
                                "our single runs; uniform if they were single runs of ours.")
    fig.job = submit("pit", {"counts": h["pit"]["histogram"],
                             "title": "the report's numbers among our single runs"})
    return fig
