"""The checks of a calibration on constructed grids where the answer is known: a planted
setting is identified and two equal settings are not; leaving one environment out recovers a
planted setting; the random-setting baseline and the ceiling counted by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from frozenlab.calibrate import build_grids, calibrate, parse_target
from frozenlab.calibration_checks import headline, identification, leave_one_out

ENVS = ("original", "reshaped", "valid")
TARGET = parse_target({"tables": {"sarsa": {"4x4": {
    env: [0.5, 0.5, 1000, 6] for env in ENVS}}}}, "t")


def rows(setting: str, reach, episodes, envs=ENVS, seeds=8):
    """Runs of one setting: per environment, ``seeds`` seeds with the given per-seed values."""
    out = []
    for env in envs:
        for k in range(seeds):
            r = reach[env][k] if isinstance(reach, dict) else reach[k]
            e = episodes[env][k] if isinstance(episodes, dict) else episodes[k]
            out.append({"lake": "4x4", "environment": env, "algorithm": "sarsa",
                        "setting": setting, "seed": k, "ratio_reaching": r,
                        "ratio_falling": 1 - r, "ratio_cut": 0.0, "episodes_to_plateau": e,
                        "final_path_length": 6.0, "shortest_path_length": 6})
    return out


def spread(centre, width, n=8):
    return list(np.linspace(centre - width, centre + width, n))


def fit(results):
    grids, _ = build_grids(pd.DataFrame(results), TARGET)
    [choice] = calibrate(pd.DataFrame(results), TARGET, grids).choices
    return grids[0], choice


def test_a_planted_setting_is_identified():
    # "planted" is centred on the target; the others are beyond every seed
    results = rows("far", spread(0.8, 0.05), spread(3000, 100))
    results += rows("planted", spread(0.5, 0.05), spread(1000, 100))
    results += rows("farther", spread(0.1, 0.05), spread(100, 10))
    grid, choice = fit(results)
    assert choice.setting == "planted"
    ident = identification(grid, grid.settings.index("planted"))
    assert ident["chosen_share"] > 0.9 and ident["identified"] and ident["near"] == []


def test_two_equal_settings_are_not_identified():
    # twins: the same distribution around the target, drawn apart; the tie is the data's
    gen = np.random.default_rng(1)
    results = []
    for name in ("twin-a", "twin-b"):
        results += rows(name, list(0.5 + gen.normal(0, 0.05, 8)),
                        list(1000 + gen.normal(0, 100, 8)))
    grid, choice = fit(results)
    ident = identification(grid, grid.settings.index(choice.setting))
    assert 0.2 < ident["chosen_share"] < 0.8
    other = next(s for s in ("twin-a", "twin-b") if s != choice.setting)
    assert [n["setting"] for n in ident["near"]] == [other]


def test_leave_one_out_recovers_a_planted_setting():
    # "planted" matches the target in every environment; "overfit" matches only in original,
    # where it is better than planted, and is far elsewhere
    results = rows("planted", spread(0.5, 0.1), spread(1000, 200))
    far = {env: spread(0.9, 0.01) for env in ENVS}
    far["original"] = spread(0.5, 0.01)
    results += rows("overfit", far, spread(1000, 20))
    grid, choice = fit(results)
    assert choice.setting == "planted"
    loo = {x["held_out"]: x for x in leave_one_out(grid, grid.settings.index("planted"))}
    assert set(loo) == set(ENVS)
    # with original left out, the others pick planted, which predicts original well
    assert loo["original"]["setting"] == "planted" and loo["original"]["same_as_chosen"]
    assert loo["original"]["score"] == pytest.approx(loo["original"]["chosen_score"])
    # with reshaped left out, original + valid still pick planted
    assert loo["reshaped"]["setting"] == "planted"


def test_baseline_and_ceiling_by_hand():
    # informative numbers per environment: reaching, falling, episode number (the length 6 is
    # the shortest path: trivial) -> 9. "hits" puts every one within its runs; "misses" none.
    results = rows("hits", spread(0.5, 0.1), spread(1000, 200))
    results += rows("misses", spread(0.9, 0.01), spread(50, 1))
    grids, _ = build_grids(pd.DataFrame(results), TARGET)
    head = headline(grids, draws=2000, seed=0)
    assert head["informative"] == 9 and head["ceiling"] == 9
    # one of two settings at random: 0 or 9, each about half the time
    assert head["baseline"]["low"] == 0 and head["baseline"]["high"] == 9
    assert head["unreachable"] == []
    grids[0].compatible[:] = [False, True]   # only "misses" may be chosen
    head = headline(grids)
    assert head["ceiling"] == 0 and head["baseline"]["median"] == 0
    assert len(head["unreachable"]) == 9


def test_a_tie_broken_by_grid_order_is_not_identified():
    # two settings with the very same runs: every resample ties them, and grid order would
    # always pick the first; the vote is split, so neither is identified
    results = rows("first", spread(0.5, 0.05), spread(1000, 100))
    results += rows("second", spread(0.5, 0.05), spread(1000, 100))
    grid, choice = fit(results)
    assert choice.setting == "first" and choice.runner_up[1] == choice.score
    ident = identification(grid, 0)
    assert ident["chosen_share"] == pytest.approx(0.5) and not ident["identified"]
