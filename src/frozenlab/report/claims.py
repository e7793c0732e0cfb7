"""The report's claims, checked against our results: :func:`check_claims` takes each claim's
verdict (:mod:`frozenlab.report.claim_checks`, one function per claim) and, for a grid study or
random lakes, how it fares across them (:mod:`frozenlab.report.robustness`).

The names of both modules are importable from here, so a reader of the claims needs one import.
"""

from __future__ import annotations

from .best import best_settings_by_cell
from .claim_checks import (
    CLAIM_CHECKS,
    NO_DATA,
    NOT_SUPPORTED,
    PARTLY,
    SIMILAR,
    SUPPORTED,
    Claim,
    Evidence,
    claim_1,
    claim_2,
    claim_3,
    claim_4,
    claim_5,
    hole_adjacency,
)
from .reference import claims as reference_claims
from .robustness import (
    FRAGILE,
    REVERSED,
    ROBUST,
    SettingsGrid,
    across_lakes,
    across_settings,
    add_robustness,
    random_lakes,
)

__all__ = ["check_claims",
           # the claims one by one (frozenlab.report.claim_checks)
           "Claim", "Evidence", "CLAIM_CHECKS", "claim_1", "claim_2", "claim_3", "claim_4",
           "claim_5", "hole_adjacency", "SUPPORTED", "NOT_SUPPORTED", "PARTLY", "NO_DATA",
           "SIMILAR",
           # across settings and lakes (frozenlab.report.robustness)
           "SettingsGrid", "across_settings", "across_lakes", "random_lakes", "add_robustness",
           "ROBUST", "REVERSED", "FRAGILE",
           # the best-setting rule the claims are checked at (frozenlab.report.best)
           "best_settings_by_cell"]


def check_claims(evidence: Evidence) -> list[Claim]:
    """Every claim of the report, in order, with its verdict on ``evidence.results`` and, for a
    grid or random lakes, how it fares across them (:attr:`Claim.across_settings`,
    :attr:`Claim.across_lakes`, :attr:`Claim.robustness` and one line of details: see
    :mod:`frozenlab.report.robustness`). A claim of ``report_tables.json`` without a check
    here is listed as ``no data``, never guessed."""
    grid = SettingsGrid(evidence.grid)
    out = []
    for i, text in enumerate(reference_claims()):
        if i >= len(CLAIM_CHECKS):
            out.append(Claim(i + 1, text, NO_DATA, [("no check written for this claim", None)]))
            continue
        out.append(add_robustness(CLAIM_CHECKS[i](evidence, text), evidence, grid))
    return out
