"""The fitting's checks, as the report shows them: read from the calibration file that
``frozenlab calibrate --write-study`` ships with the package (``frozenlab/data/calibration.json``,
format 1) for the built-in ``report`` study, whose settings it chose.

What it shows, per (lake, algorithm): the chosen setting, its score (the fit's distance, one
unit: :func:`frozenlab.metrics.runs_score` summed over the target numbers), the runner-up and
the margin to it, the share of seed resamples in which the choice is chosen, whether the data
identify it and the settings they do not tell apart from it, whether it is compatible with the
report's protocol (its cut share at the check's cap), and the leave-one-environment-out scores;
then the (lake, algorithm) pairs that cannot be compared, the headline's baseline and ceiling,
and the cap check. Every number comes from the file.

The section is shown only for a results directory of the built-in ``report`` study: its
``study.json`` has the fingerprint (name and cells, seeds left out) of the shipped
``report.toml`` (:func:`is_builtin_report`), so ``frozenlab reproduce --seeds N`` shows it and a
study of other settings, even one named ``report``, does not: the file describes the fit of the
shipped settings only.

- :func:`is_builtin_report`: the rule above (the file is read by
  :func:`frozenlab.report.calibration_file.load_calibration`).
- :func:`section`: the report's section of a calibration dict.
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

from .calibration_file import check_calibration
from .sections import Section, Table
from .style import algorithm_label

__all__ = ["SECTION", "is_builtin_report", "section"]

#: The section's heading.
SECTION = "The fitting's checks"


def is_builtin_report(directory) -> bool:
    """Whether the results directory ``directory`` holds the built-in ``report`` study: its
    ``study.json`` has the fingerprint of the shipped ``report.toml`` (seeds aside). False for
    anything else, a directory without a readable ``study.json`` included."""
    from ..study import builtin_study_path, read_study

    try:
        stored = json.loads((Path(directory) / "study.json").read_text("utf-8"))
    except (OSError, ValueError, TypeError):
        return False
    if not isinstance(stored, dict) or stored.get("name") != "report":
        return False
    with resources.as_file(builtin_study_path("report")) as path:
        return stored.get("fingerprint") == read_study(path).fingerprint


def _num(x, digits: int = 4) -> str:
    """A number as the file has it (up to ``digits`` significant digits); n/a for none."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return f"{x:,}"
    return f"{float(x):.{digits}g}"


def _pct(x) -> str:
    return "n/a" if x is None else f"{100 * float(x):.3g}%"


def _label(algorithm) -> str:
    try:
        return algorithm_label(algorithm)
    except (KeyError, ValueError):
        return str(algorithm)


def _choices(data: dict) -> tuple[list[str], list[list[str]]]:
    head = ["lake", "algorithm", "chosen setting", "score", "runner-up", "its score", "margin",
            "chosen in resamples", "identified", "not told apart from it", "compatible",
            "cut at the check"]
    rows = []
    for c in data.get("choices", []):
        runner = c.get("runner_up") or {}
        rows.append([str(c.get("lake")), _label(c.get("algorithm")), str(c.get("setting")),
                     _num(c.get("score")), str(runner.get("setting", "none")),
                     _num(runner.get("score")), _num(c.get("margin")),
                     _pct(c.get("chosen_share")), _num(bool(c.get("identified"))),
                     "; ".join(map(str, c.get("near") or [])) or "none",
                     _num(bool(c.get("compatible"))), _pct(c.get("cut_share_at_check"))])
    return head, rows


def _leave_one_out(data: dict) -> tuple[list[str], list[list[str]]]:
    head = ["lake", "algorithm", "held out", "fitted on the others", "its held-out score",
            "the choice's held-out score"]
    rows = [[str(c.get("lake")), _label(c.get("algorithm")), str(h.get("held_out")),
             str(h.get("setting")), _num(h.get("score")), _num(h.get("chosen_score"))]
            for c in data.get("choices", []) for h in c.get("leave_one_out") or []]
    return head, rows


def _cap_check(cap: dict) -> tuple[list[str], list[list[str]]]:
    head = ["lake", "algorithm", "environment", "number", f"at cap {_num(cap.get('chosen'))}",
            "at 10× the cap", "seeds' spread", "converged"]
    rows = [[str(r.get("lake")), _label(r.get("algorithm")), str(r.get("environment")),
             str(r.get("metric")), _num(r.get("at_cap")), _num(r.get("at_10x")),
             _num(r.get("spread")), _num(bool(r.get("converged")))]
            for r in cap.get("check") or []]
    return head, rows


def section(data: dict | None) -> Section | None:
    """The report's section of a calibration dict (the schema of :data:`CALIBRATION_FILE`,
    format 1); None for None. Every number is the file's."""
    if data is None:
        return None
    data = check_calibration(data)
    study = data.get("study") or {}
    seeds = study.get("seeds") or []
    text = [
        f"The settings of the tables were chosen by `frozenlab calibrate` on the study "
        f"{study.get('name', '?')!r} (seeds {', '.join(map(str, seeds)) or '?'}, cap "
        f"{_num(study.get('step_cap'))} moves), none of the seeds reported here. Each target "
        "number is scored by where it falls among that setting's single runs, one unit for "
        "every number (0 at their median, 1 beyond all of them), and the scores are summed; "
        "the statistic of the headline is "
        f"{data.get('statistic', 'not stated')}.",
        "A choice is identified when it is chosen in most resamples of the seeds; the settings "
        "the data do not tell apart from it are listed beside it. A setting is compatible with "
        "the report's protocol (an episode ends only at the goal or in a hole) when at most 1% "
        "of its episodes are cut at the check's cap. Leave one environment out: the setting "
        "fitted on the other two environments, and its score on the one held out, beside the "
        "score there of the setting chosen on all three.",
    ]
    blocks: list[str | Table] = [*text, Table("Choices", *_choices(data))]
    loo = _leave_one_out(data)
    if loo[1]:
        blocks.append(Table("Leave one environment out", *loo))
    headline = data.get("headline")
    if headline:
        base = headline.get("baseline") or {}
        blocks.append(
            f"What fitting adds and what the grid allows, with the headline's statistic over "
            f"the {_num(headline.get('informative'))} informative numbers: one grid setting "
            f"per lake and algorithm drawn at random matches a median of "
            f"{_num(base.get('median'))} (range {_num(base.get('low'))} to "
            f"{_num(base.get('high'))} over {_num(base.get('draws'))} draws); the best setting "
            f"of the grid per lake and algorithm matches {_num(headline.get('ceiling'))}.")
        unreachable = headline.get("unreachable") or []
        if unreachable:
            blocks.append("No setting of the grid matches: " + "; ".join(
                f"{u.get('metric')} of {_label(u.get('algorithm'))} on the {u.get('lake')} "
                f"lake, {u.get('environment')} environment" for u in unreachable) + ".")
    for nc in data.get("not_comparable") or []:
        blocks.append(f"Not comparable: {_label(nc.get('algorithm'))} on the {nc.get('lake')} "
                      f"lake ({nc.get('why', 'no reason given')}); its cells are marked not "
                      "comparable, not ✗.")
    cap = data.get("cap")
    if cap:
        head, rows = _cap_check(cap)
        moved = sum(1 for r in cap.get("check") or [] if not r.get("converged"))
        blocks.append(
            f"The cap of the reported runs: {_num(cap.get('chosen'))} moves, chosen where the "
            "numbers have converged: each should move by less than the seeds' spread when the "
            f"cap grows by 10× ({moved} of {len(rows)} checked numbers do not).")
        blocks.append(Table("The cap check", head, rows))
    return Section(SECTION, "fitting", blocks, data=data)
