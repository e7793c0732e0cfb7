"""The report's section on the training lengths the target's printed digits allow
(:func:`frozenlab.calibration.digits.training_lengths`), beside this study's own lengths."""

from __future__ import annotations

import pandas as pd

from ..calibration.digits import FAMILIES, training_lengths
from ..calibration_target import Target
from .sections import Section, Table

__all__ = ["SECTION", "digits_section"]

SECTION = "The training lengths the report's digits allow"
_FAMILY = {"td": "SARSA and Q-learning", "mc": "Monte Carlo"}


def _fitted(results: pd.DataFrame) -> dict[tuple[str, str], int]:
    """This study's training length per (lake, family): the most common among its runs."""
    out = {}
    for family, members in FAMILIES.items():
        rows = results[results["algorithm"].isin(members)]
        for lake, group in rows.groupby("lake"):
            out[(str(lake), family)] = int(pd.to_numeric(group["episodes"]).mode().iloc[0])
    return out


def _bf(value: float | None) -> str:
    return "impossible" if value is None else f"10^{value:.1f}"


def digits_section(results: pd.DataFrame, target: Target | None) -> Section | None:
    """The section, or None without a target."""
    if target is None or "episodes" not in results.columns:
        return None
    found = training_lengths(target, fitted=_fitted(results))
    if not found["lengths"]:
        return None
    rows = []
    for d in found["lengths"]:
        rows.append([d["lake"], _FAMILY[d["family"]], f"{d['best']:,}",
                     f"{d['runner_up']:,} ({_bf(d['log10_bf_runner_up'])})", f"{d['bound']:,}",
                     "—" if d["fitted"] is None else
                     f"{d['fitted']:,} ({_bf(d['log10_bf_fitted'])})",
                     ", ".join(d["cut_rows"]) or "none"])
    text = [
        "Each row of the report prints its ratio of reaching and of falling from one run of N "
        "episodes (k_reach / N and k_fall / N, every episode ending at the goal or in a hole), "
        "by one print rule, with trailing zeros stripped. For each lake and family of learners "
        "(one N for all their rows), the likelihood of every N from 500 to 500,000 in steps "
        "of 100; the episode numbers bound N from below. The tables support "
        f"{found['rule']} (Bayes factor {_bf(found['log10_rule_bayes_factor'])} against the "
        "other rule). Beside the most likely N: the next most likely one and this study's N, "
        "each with how much less likely it is (Bayes factor), and the rows that need cut "
        "episodes at the most likely N.",
    ]
    head = ["lake", "learners", "most likely N", "runner-up", "bound (episode numbers)",
            "this study's N", "rows needing cuts"]
    return Section(SECTION, "digits", [*text, Table("", head, rows)], data=found)
