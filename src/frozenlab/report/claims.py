"""The report's claims, checked against our results: :func:`check_claims` takes each claim's
verdict (:mod:`frozenlab.report.claim_checks`, one function per claim) and, for a grid study or
random lakes, how it fares across them (:mod:`frozenlab.report.robustness`).
"""

from __future__ import annotations

from .claim_checks import CLAIM_CHECKS, NO_DATA, Claim, Evidence
from .reference import claims as reference_claims
from .robustness import SettingsGrid, add_robustness

__all__ = ["check_claims"]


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
