"""The claims of the built-in report study beside their verdicts elsewhere, read from a shipped
summary (``frozenlab/data/claims_summary.json``, written by ``docs/regenerate.sh`` from the
reports of the built-in ``common``, ``calibration`` and ``lakes`` studies): each claim's verdict
at the common setting (one setting for every method: the fair comparison), across the
calibration sweep's settings and across 20 random 10x10 lakes. ``frozenlab reproduce`` runs
only the fitted settings; with this summary its report shows what the README shows.

- :func:`summary`: the summary of three studies' ``claims.json`` lists.
- :func:`load_summary`: the shipped one (None if the package has none).
- :func:`attach`: the summary's entries on the report study's claims, and their lines."""

from __future__ import annotations

import json
from importlib import resources

from .claim_checks import Claim, points_text
from .robustness import across_line, robustness_word

__all__ = ["SHIPPED", "summary", "load_summary", "attach", "attach_shipped", "common_line"]

SHIPPED = "frozenlab/data/claims_summary.json"
#: How the summary names where each entry comes from.
SOURCES = {
    "common": "the built-in common study, one setting for every method, 20 seeds, which "
              "`frozenlab reproduce --study common` runs",
    "across_settings": "the calibration sweep's settings (`frozenlab run calibration`)",
    "across_lakes": "the fitted settings on 20 random 10x10 lakes (`frozenlab reproduce "
                    "--study lakes`)",
}


def _common(claim: dict) -> dict:
    numbers = claim.get("numbers") or {}
    keep = {k: numbers[k] for k in ("sarsa_minus_q_4x4", "sarsa_minus_q_10x10", "confounds")
            if k in numbers}
    return {"verdict": claim["verdict"], "parts": claim.get("parts", []), "numbers": keep}


def summary(common: list[dict], calibration: list[dict], lakes: list[dict]) -> dict:
    """``{"sources": ..., "claims": {number: {"common", "across_settings", "across_lakes"}}}``
    from the ``claims.json`` of the common study's report, the calibration sweep's and the
    random lakes'."""
    out: dict = {}
    for c in common:
        out.setdefault(str(c["number"]), {})["common"] = _common(c)
    for c in calibration:
        out.setdefault(str(c["number"]), {})["across_settings"] = c.get("across_settings")
    for c in lakes:
        out.setdefault(str(c["number"]), {})["across_lakes"] = c.get("across_lakes")
    return {"sources": SOURCES, "claims": out}


def load_summary() -> dict | None:
    """The shipped summary, or None when the package has none."""
    path = resources.files("frozenlab").joinpath("data/claims_summary.json")
    if not path.is_file():
        return None
    return json.loads(path.read_text("utf-8"))


def common_line(entry: dict) -> str:
    """The line of a claim's verdict at the common setting (and for claim 3 its numbers)."""
    text = (f"at the common setting ({SOURCES['common']}; from the shipped summary): "
            f"{entry['verdict']}")
    numbers = entry.get("numbers") or {}
    if "sarsa_minus_q_10x10" in numbers:
        text += (f"; SARSA − Q-learning ratio of reaching at the common ε, paired by seed: "
                 f"4x4 {points_text(numbers.get('sarsa_minus_q_4x4'))}, 10x10 "
                 f"{points_text(numbers['sarsa_minus_q_10x10'])}")
        success = (numbers.get("confounds") or {}).get("success_probability") or {}
        if success:
            text += (f"; their final greedy policies' success (exploration removed): 4x4 "
                     f"{points_text(success.get('4x4'))}, 10x10 "
                     f"{points_text(success.get('10x10'))}")
    return text


def attach(claims: list[Claim], shipped: dict | None) -> list[Claim]:
    """The summary's entries on ``claims`` (the built-in report study's): ``at_common`` and,
    where the study itself has none, ``across_settings``, ``across_lakes`` and the robustness
    word (recounted by today's rule from the summary's counts), each with its line in the
    details. Returns ``claims``."""
    if not shipped:
        return claims
    for claim in claims:
        entry = shipped["claims"].get(str(claim.number))
        if not entry:
            continue
        if entry.get("common"):
            claim.at_common = entry["common"]
            claim.details.append(common_line(entry["common"]))
        added = False
        if claim.across_settings is None and entry.get("across_settings"):
            s = dict(entry["across_settings"])
            s["robustness"] = robustness_word(s["settings"], s["holds"], s["reversed"])
            claim.across_settings, claim.robustness = s, s["robustness"]
            added = True
        if claim.across_lakes is None and entry.get("across_lakes"):
            lk = dict(entry["across_lakes"])
            lk["robustness"] = robustness_word(lk["lakes"], lk["holds"], lk["reversed"])
            claim.across_lakes = lk
            added = True
        if added:
            claim.details.append(across_line(claim) + " (shipped summary)")
    return claims


def attach_shipped(claims: list[Claim]) -> list[Claim]:
    """:func:`attach` of the shipped summary (:func:`load_summary`)."""
    return attach(claims, load_summary())
