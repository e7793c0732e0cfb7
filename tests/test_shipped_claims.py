"""The claims of the built-in report study beside their verdicts elsewhere, from a summary of
other studies' claims (frozenlab.report.shipped_claims): at the common setting, across the
sweep's settings and across random lakes, the robustness recounted by today's rule."""

from __future__ import annotations

import json

from frozenlab.report.claim_checks import SUPPORTED, Claim
from frozenlab.report.robustness import DOES_NOT_HOLD, REVERSED
from frozenlab.report.shipped_claims import attach, load_summary, summary


def _diff(mean):
    return {"mean": mean, "low": mean - 0.01, "high": mean + 0.01, "n": 40, "p_value": 0.01}


ACROSS = {"settings": 52, "holds": 0, "reversed": 50, "no_data": 0, "robustness": "fragile",
          "best_settings": {"holds": False, "reversed": True, "verdict": "partly"}}
LAKES = {"lakes": 20, "holds": 0, "reversed": 0, "no_data": 0, "robustness": "fragile"}


def test_attach_puts_the_common_verdict_and_the_recounted_robustness_on_the_claims():
    common = [{"number": 3, "verdict": "partly", "parts": [],
               "numbers": {"sarsa_minus_q_4x4": _diff(0.0275), "sarsa_minus_q_10x10":
                           _diff(-0.007), "confounds": {"success_probability": {
                               "4x4": _diff(0.0), "10x10": _diff(-0.05)}},
                           "mc_minus_sarsa_4x4": _diff(-0.1)}}]
    shipped = json.loads(json.dumps(summary(common, [{"number": 3, "across_settings": ACROSS}],
                                            [{"number": 3, "across_lakes": LAKES}])))
    assert set(shipped["claims"]["3"]["common"]["numbers"]) == {
        "sarsa_minus_q_4x4", "sarsa_minus_q_10x10", "confounds"}
    claim = Claim(3, "SARSA beats Q-learning on 10x10", SUPPORTED)
    other = Claim(4, "another", SUPPORTED)
    attach([claim, other], shipped)
    assert claim.verdict == SUPPORTED  # the fitted settings' own verdict is kept
    assert claim.at_common is not None and claim.at_common["verdict"] == "partly"
    # stored as fragile by the rule before; 50 of 52 reversed reads reversed, 0 of 20 lakes
    # (none reversed) does not hold
    assert claim.robustness == REVERSED and claim.across_settings is not None
    assert claim.across_lakes is not None and claim.across_lakes["robustness"] == DOES_NOT_HOLD
    common_line, across = claim.details
    assert common_line.startswith("at the common setting (the built-in common study, one "
                                  "setting for every method")
    assert "partly" in common_line and "10x10 -0.7 points [-1.7, +0.3] (40 pairs)" in common_line
    assert "final greedy policies' success (exploration removed)" in common_line
    assert "Across 52 grid points shared by the algorithms: holds in 0, reversed in 50 " \
           "(reversed)" in across
    assert "across 20 random 10x10 lakes: holds in 0 (does not hold)" in across
    assert across.endswith("(shipped summary)")
    assert other.details == [] and other.at_common is None
    assert attach([claim], None) == [claim]


def test_the_shipped_summary_has_every_claim_of_the_report():
    shipped = load_summary()
    assert shipped is not None, "frozenlab/data/claims_summary.json (docs/regenerate.sh)"
    assert set(shipped["claims"]) == {"1", "2", "3", "4", "5"}
    assert all(entry["common"]["verdict"] for entry in shipped["claims"].values())
    assert shipped["claims"]["3"]["across_settings"]["settings"] > 1
