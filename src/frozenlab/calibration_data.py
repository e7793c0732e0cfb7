"""A whole calibration of a finished grid study, as data: the fit (:mod:`frozenlab.calibrate`),
its protocol checks (:mod:`frozenlab.calibration_protocol`), its checks on the data
(:mod:`frozenlab.calibration_checks`) and the grid's per-setting summary, in one JSON-ready
dict. ``frozenlab calibrate DIR --write-data FILE`` writes it; the built-in report study's is
shipped as ``frozenlab/data/calibration.json`` and
:func:`frozenlab.report.calibration_file.load_calibration` reads it (the report shows its
baseline, ceiling, identification, leave-one-out scores and cap check).

Format 1::

    {"format": 1, "study": {"name", "seeds", "step_cap"}, "target", "score",
     "statistic", "headline": {"informative", "baseline": {"median", "low", "high", "draws"},
                               "ceiling", "unreachable": [{lake, algorithm, environment,
                                                           metric}]},
     "choices": [{lake, algorithm, setting, score, runner_up, margin, chosen_share,
                  identified, near, compatible, cut_at_sweep_cap, cut_share_at_check,
                  leave_one_out: [...], cells: [...]}],
     "not_comparable": [{lake, algorithm, why}],
     "protocol": [{lake, algorithm, sweep_cap, check_cap, max_cut, checked,
                   compatible_settings, settings}],
     "cap": {"chosen": cap or None, "lakes": {lake: {"chosen", "caps"}}, "check": [...]},
     "grid": [{lake, algorithm, setting, environment, compatible, runs: {key: [per seed]}}]}
"""

from __future__ import annotations

import json
import math
from typing import Any

from ._files import jsonable
from .calibrate import SCORE, VALUE_KEYS, Calibration, Target, build_grids, calibrate
from .calibration_checks import headline, identification, leave_one_out
from .calibration_protocol import (
    CHECK_CAP,
    MAX_CUT,
    Say,
    cap_check,
    check_protocol,
    protocol_of,
    screen,
)
from .metrics import RUNS_SHARE

__all__ = ["FORMAT", "SHIPPED_DATA", "calibration_data", "dumps"]

FORMAT = 1
SHIPPED_DATA = "frozenlab/data/calibration.json"


def _round(x: float | None) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return float(f"{x:.6g}")


def calibration_data(results, study: dict, target: Target, *, check: bool = False,
                     workers: int = 1, say: Say | None = None
                     ) -> tuple[Calibration, dict[str, Any]]:
    """Calibrate ``results`` (the finished grid study whose ``study.json`` dict is ``study``)
    against ``target`` and return the :class:`~frozenlab.calibrate.Calibration` and the data
    of the module docstring. ``check``: run the protocol checks that train (candidates at a cap
    of 10⁴, the cap check), on ``workers`` processes; without it only the sweep's own cut
    shares screen the settings and ``cap`` is None."""
    grids, skipped = build_grids(results, target)
    protocol: dict[tuple[str, str], dict] = {}
    for g in grids:
        if check:
            kwargs = {} if say is None else {"say": say}
            protocol[g.lake, g.algorithm] = check_protocol(study, g, workers, **kwargs)
        else:
            cap = protocol_of(study, g.lake)
            protocol[g.lake, g.algorithm] = {"sweep_cap": cap, "check_cap": CHECK_CAP,
                                             "max_cut": MAX_CUT, "settings": screen(g, cap),
                                             "checked": 0, "runs": {}}
    cal = calibrate(results, target, grids)
    cal.skipped = skipped
    chosen: dict[tuple[str, str], int] = {}
    not_comparable: list[dict] = []
    for g, c in zip(grids, cal.choices, strict=True):
        if c.setting is None:
            not_comparable.append({
                "lake": g.lake, "algorithm": g.algorithm,
                "why": f"no setting of the grid cuts at most {100 * MAX_CUT:g}% of its episodes "
                       f"at a cap of {CHECK_CAP} in every environment"})
            continue
        s = g.settings.index(c.setting)
        chosen[g.lake, g.algorithm] = s
        c.checks.update(identification(g, s))
        c.checks["leave_one_out"] = leave_one_out(g, s)
        c.checks["compatible"] = True
        c.checks["cut_at_sweep_cap"] = float(g.values["ratio_cut"][s].mean(axis=1).max())
    caps = cap_check(study, grids, chosen, protocol, workers,
                     **({} if say is None else {"say": say})) if check else None
    for c in cal.choices:
        if caps is not None and c.setting is not None:
            c.checks["cut_share_at_check"] = caps["cut_at_check"].get(f"{c.lake}/{c.algorithm}")
    lake_caps = {} if caps is None else {k: v["chosen"] for k, v in caps["lakes"].items()}
    data: dict[str, Any] = {
        "format": FORMAT,
        "study": {"name": study.get("name"), "seeds": list(study.get("seeds", [])),
                  "step_cap": max((c for c in (protocol_of(study, g.lake) for g in grids)
                                   if c is not None), default=None)},
        "target": cal.target, "score": SCORE,
        "statistic": (f"within the middle {100 * RUNS_SHARE:g}% of single runs "
                      "(frozenlab.metrics.within_runs; the report's falling against our "
                      "falling + cut)"),
        "headline": headline(grids),
        "choices": [c.to_dict() for c in cal.choices],
        "not_comparable": not_comparable,
        "skipped": skipped,
        "protocol": [{"lake": lake, "algorithm": alg,
                      **{k: v for k, v in p.items() if k not in ("runs", "settings")},
                      "compatible_settings": int(sum(s["status"] == "compatible"
                                                     for s in p["settings"])),
                      "settings": p["settings"]}
                     for (lake, alg), p in protocol.items()],
        "cap": None if caps is None else {
            "chosen": max((v for v in lake_caps.values() if v is not None), default=None),
            "lakes": caps["lakes"], "check": caps["check"], "cap_limit": caps["cap_limit"]},
        "grid": [{"lake": g.lake, "algorithm": g.algorithm, "setting": setting,
                  "environment": env, "compatible": bool(g.compatible[s]),
                  "runs": {key: [_round(v) for v in g.values[key][s, e]]
                           for key in VALUE_KEYS}}
                 for g in grids for s, setting in enumerate(g.settings)
                 for e, env in enumerate(g.environments)],
    }
    return cal, data


def dumps(data: dict[str, Any]) -> str:
    """The data as JSON text: floats to 6 significant digits, NaN as null, one grid row a
    line (a diff of a refit reads setting by setting)."""
    clean: dict[str, Any] = jsonable(data, _round)
    grid = clean.pop("grid", [])
    head = json.dumps(clean, indent=1, ensure_ascii=False)
    rows = ",\n".join("  " + json.dumps(row, ensure_ascii=False) for row in grid)
    return head[:-2] + ',\n "grid": [\n' + rows + "\n ]\n}\n"
