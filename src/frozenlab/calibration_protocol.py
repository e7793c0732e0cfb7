"""The target's protocol, honoured by a calibration (:mod:`frozenlab.calibrate`): which settings
of a grid study are compatible with it, and at which safety cap a fitted study's numbers have
converged. Unlike the fit, these checks train runs again, at longer caps.

Compatible settings
===================

Under the report's protocol an episode ends only at the goal or in a hole. A run of ours that
circles is cut by the safety cap (``step_cap``); a setting whose episodes are often cut does not
describe the report's runs at all, whatever its numbers. A setting is *compatible* when at most
:data:`MAX_CUT` (1%) of its episodes are cut at a cap of :data:`CHECK_CAP` (10⁴ moves), in every
environment (the mean over the sweep's seeds). The sweep itself runs at a shorter cap, so:

- a setting that cuts at most 1% at the sweep's cap is taken as compatible (an episode cut at
  10⁴ moves is cut at the shorter cap too, under the same policy);
- one that cuts more than :data:`SCREEN` (50%) at the sweep's cap is not (the longer cap would
  have to end 49 of every 50 circling episodes);
- in between, :func:`check_protocol` trains the best-scoring candidates again at 10⁴ on the
  sweep's seeds, in score order, until one is compatible (at most :data:`CANDIDATES` of them):
  each is compatible exactly when its runs at 10⁴ cut at most 1%. The chosen setting is trained
  at 10⁴ in any case (:func:`cap_check`), and its cut share there is reported.

Without the check (:func:`screen` alone) only the first rule admits a setting. A study with an
ordinary step limit (``max_steps`` N) has no such protocol: all its settings are compatible.

The converged cap
=================

:func:`cap_check` trains each chosen setting at caps 10× apart (from the sweep's own, on the
sweep's seeds) and, per lake, chooses the smallest cap of at least :data:`CHECK_CAP` (where
compatibility is defined) at which every number of every chosen
setting (ratio of reaching, falling + cut, episode number, episode length; per environment)
moves by at most the seeds' spread (the root mean square of the two caps' standard deviations
over seeds) when the cap grows 10×, and so does the share of seeds that have a value (found /
never) against the spread of that 0/1 indicator. When no cap up to :data:`CAP_LIMIT` converges, the
fitted study takes the longest cap tried, and says so.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable

import numpy as np

from .calibrate import COLUMNS, VALUE_KEYS, Grid, our_values, setting_scores

__all__ = ["CHECK_CAP", "MAX_CUT", "SCREEN", "CANDIDATES", "CAP_LIMIT", "screen",
           "check_protocol", "cap_check", "protocol_of"]

CHECK_CAP = 10_000
MAX_CUT = 0.01
SCREEN = 0.5
CANDIDATES = 10
#: The longest cap :func:`cap_check` tries.
CAP_LIMIT = 1_000_000

Say = Callable[[str], None]


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def protocol_of(study: dict, lake: str) -> int | None:
    """The sweep's safety cap of ``lake`` when its runs are under the report's protocol
    (``max_steps`` none), else None."""
    cells = [c for c in study["cells"] if c["lake"] == lake]
    if not cells or any(c.get("max_steps") is not None for c in cells):
        return None
    return int(cells[0]["step_cap"])


def screen(grid: Grid, sweep_cap: int | None) -> list[dict]:
    """Set ``grid.compatible`` from the sweep's own cut shares (no training): every setting when
    ``sweep_cap`` is None (no protocol), else those cutting at most :data:`MAX_CUT` in every
    environment. Returns each setting's status: ``{"setting", "cut" (the worst environment's
    share at the sweep's cap), "status"}``, status ``compatible``, ``screened out`` (more than
    :data:`SCREEN`) or ``unchecked``."""
    worst = grid.values["ratio_cut"].mean(axis=2).max(axis=1)
    if sweep_cap is None:
        grid.compatible = np.ones(len(grid.settings), dtype=bool)
        return [{"setting": s, "cut": float(c), "status": "compatible"}
                for s, c in zip(grid.settings, worst, strict=True)]
    grid.compatible = worst <= MAX_CUT
    status = np.where(worst <= MAX_CUT, "compatible",
                      np.where(worst > SCREEN, "screened out", "unchecked"))
    return [{"setting": s, "cut": float(c), "status": str(st)}
            for s, c, st in zip(grid.settings, worst, status, strict=True)]


def _configs(study: dict, grid: Grid, setting: str, cap: int) -> list[dict]:
    by_env = {c["environment"]: c for c in study["cells"]
              if c["lake"] == grid.lake and c["algorithm"] == grid.algorithm
              and c.get("setting", "default") == setting}
    return [{**by_env[env], "step_cap": int(cap), "seed": int(seed)}
            for env in grid.environments for seed in grid.seeds]


def _train(configs: list[dict], workers: int):
    """The summaries of ``configs``' runs, as a DataFrame with ``environment`` and ``seed``."""
    import pandas as pd

    from .study.compute import compute_results

    rows = []
    for config, result in zip(configs, compute_results(configs, workers), strict=True):
        rows.append({**result.summary(), "environment": config["environment"],
                     "seed": config["seed"]})
    return pd.DataFrame(rows)


def _block(grid: Grid, frame) -> dict[str, np.ndarray]:
    """Per key of :data:`~frozenlab.calibrate.VALUE_KEYS`, an (environments, seeds) array of
    ``frame``'s runs, ordered as the grid's (:func:`~frozenlab.calibrate.our_values`)."""
    by_env = [frame[frame["environment"] == env].sort_values("seed")
              for env in grid.environments]
    return {key: np.stack([our_values(g, key) for g in by_env]) for key in VALUE_KEYS}


def check_protocol(study: dict, grid: Grid, workers: int = 1, say: Say = _stderr) -> dict:
    """:func:`screen`, then train the best-scoring unchecked candidates at :data:`CHECK_CAP`
    (module docstring) until one is compatible. Sets ``grid.compatible``; returns
    ``{"sweep_cap", "check_cap", "max_cut", "settings": screen's statuses (checked ones with
    ``cut_at_check``), "checked": how many were trained}`` and keeps each checked setting's
    runs at the check cap in ``"runs"`` (setting -> arrays, for :func:`cap_check`)."""
    sweep_cap = protocol_of(study, grid.lake)
    statuses = screen(grid, sweep_cap)
    out: dict = {"sweep_cap": sweep_cap, "check_cap": CHECK_CAP, "max_cut": MAX_CUT,
                 "screen": SCREEN, "settings": statuses, "checked": 0, "runs": {}}
    if sweep_cap is None or sweep_cap >= CHECK_CAP:
        return out
    scores = setting_scores(grid)
    best_compatible = min((scores[i] for i in range(len(grid.settings)) if grid.compatible[i]),
                          default=math.inf)
    order = sorted((i for i, st in enumerate(statuses) if st["status"] == "unchecked"
                    and scores[i] < best_compatible), key=lambda i: (scores[i], i))
    for i in order[:CANDIDATES]:
        setting = grid.settings[i]
        say(f"{grid.lake} {grid.algorithm}: checking {setting} at a cap of {CHECK_CAP} "
            f"(cut {100 * statuses[i]['cut']:.1f}% at {sweep_cap})")
        runs = _block(grid, _train(_configs(study, grid, setting, CHECK_CAP), workers))
        out["runs"][setting] = runs
        out["checked"] += 1
        cut = float(runs["ratio_cut"].mean(axis=1).max())
        statuses[i]["cut_at_check"] = cut
        ok = cut <= MAX_CUT
        statuses[i]["status"] = "compatible" if ok else "incompatible"
        grid.compatible[i] = ok
        if ok:
            break
    return out


def _within_spread(a: np.ndarray, b: np.ndarray) -> float:
    """The seeds' spread at two caps: the root mean square of each cap's standard deviation
    (ddof 1; a cap with one value adds none), so that the move between the caps is not part of
    it."""
    parts = [float(x.var(ddof=1)) for x in (a, b) if x.size > 1]
    return float(np.sqrt(np.mean(parts))) if parts else 0.0


def _moves(low: np.ndarray, high: np.ndarray) -> tuple[float | None, float | None, float, bool]:
    """Means over seeds at a cap and at 10× (the seeds with a value), the seeds' spread
    (:func:`_within_spread`) and whether the number has converged: its mean moved by at most
    that spread, and the share of seeds with a value (found, not never) by at most the spread
    of that share's 0/1 indicator."""
    a, b = low[np.isfinite(low)], high[np.isfinite(high)]
    ma = float(a.mean()) if a.size else None
    mb = float(b.mean()) if b.size else None
    spread = _within_spread(a, b)
    fa, fb = np.isfinite(low).astype(float), np.isfinite(high).astype(float)
    ok = abs(float(fb.mean()) - float(fa.mean())) <= _within_spread(fa, fb) + 1e-12
    if ma is not None and mb is not None:
        ok = ok and abs(mb - ma) <= spread + 1e-12 * max(1.0, abs(ma))
    return ma, mb, spread, ok


def cap_check(study: dict, grids: list[Grid], chosen: dict[tuple[str, str], int],
              checked: dict[tuple[str, str], dict], workers: int = 1,
              say: Say = _stderr) -> dict:
    """For the lakes under the protocol: the chosen settings (``chosen[lake, algorithm]`` = the
    setting's index in its grid) trained at caps 10× apart, and per lake the smallest cap at
    which every number converged (module docstring). ``checked[lake, algorithm]`` holds runs
    already trained at some cap (setting -> arrays), reused. Returns ``{"lakes": {lake:
    {"chosen": cap or None, "caps": [...]}}, "check": [rows], "cut_at_check": {...}}``."""
    rows: list[dict] = []
    lakes: dict[str, dict] = {}
    cut_at_check: dict[str, float] = {}
    for lake in dict.fromkeys(g.lake for g in grids):
        sweep_cap = protocol_of(study, lake)
        mine = [g for g in grids if g.lake == lake and (g.lake, g.algorithm) in chosen]
        if sweep_cap is None or not mine:
            continue
        runs: dict[tuple[str, int], dict[str, np.ndarray]] = {}
        for g in mine:
            s = chosen[g.lake, g.algorithm]
            runs[g.algorithm, sweep_cap] = {k: v[s] for k, v in g.values.items()}
            kept = checked.get((g.lake, g.algorithm), {}).get("runs", {})
            if g.settings[s] in kept:
                runs[g.algorithm, CHECK_CAP] = kept[g.settings[s]]
        cap, caps, found = sweep_cap, [sweep_cap], None
        while cap < CAP_LIMIT:
            bigger = cap * 10
            caps.append(bigger)
            converged = True
            for g in mine:
                s = chosen[g.lake, g.algorithm]
                if (g.algorithm, bigger) not in runs:
                    say(f"{lake} {g.algorithm}: training {g.settings[s]} at a cap of {bigger}")
                    runs[g.algorithm, bigger] = _block(g, _train(
                        _configs(study, g, g.settings[s], bigger), workers))
                if bigger == CHECK_CAP:
                    cut_at_check[f"{lake}/{g.algorithm}"] = float(
                        runs[g.algorithm, bigger]["ratio_cut"].mean(axis=1).max())
                for e, env in enumerate(g.environments):
                    for key in COLUMNS:
                        a, b, spread, ok = _moves(runs[g.algorithm, cap][key][e],
                                                  runs[g.algorithm, bigger][key][e])
                        rows.append({"lake": lake, "algorithm": g.algorithm, "environment": env,
                                     "metric": key, "cap": cap, "at_cap": a, "at_10x": b,
                                     "spread": spread, "converged": ok})
                        converged &= ok
            if converged and cap >= CHECK_CAP:  # compatibility is defined at CHECK_CAP
                found = cap
                break
            cap = bigger
        lakes[lake] = {"chosen": found, "caps": caps}
    return {"lakes": lakes, "check": rows, "cut_at_check": cut_at_check,
            "cap_limit": CAP_LIMIT}
