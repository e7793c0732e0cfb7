"""The report's measured sections against answers worked out independently.

- Long episodes (``report.long_episodes``): on hand-built lakes where the answer is known in
  closed form (a policy that bumps into a wall for ever: still going = 1; one that reaches in k
  moves; a start with a leak of ε/2 a move), and on the 4x4 lake against a simulation of the
  same ε-greedy policy in NumPy.
- The stable reading's sensitivity (``report.stable``): every cell is
  ``metrics.episodes_to_plateau`` of constructed traces, medians and nevers counted by hand.
- The fitting's checks (``report.fitting``): every number of a constructed calibration dict
  appears in the section's text; no section without a file; a wrong format is one line.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from frozenlab.metrics import episodes_to_plateau
from frozenlab.model import CONTINUE, FAIL, GOAL, TabularModel
from frozenlab.report import fitting, long_episodes, stable

LEFT, DOWN, RIGHT, UP = range(4)


# --------------------------------------------------------------------------- long episodes
def test_a_policy_that_bumps_into_the_wall_for_ever_is_still_going():
    model = TabularModel.from_lake(["SFG", "FFF"])
    q = np.zeros((model.n_states, model.n_actions))
    q[:, LEFT] = 1.0  # left from the start: the wall, for ever
    got = long_episodes.long_episode_shares(model, q, 0.0, cap=7, bound=10**6)
    assert got == {"long": 1.0, "reached": 0.0, "fell": 0.0, "going": 1.0}, got


def test_a_policy_that_reaches_in_k_moves_is_long_only_under_a_cap_below_k():
    model = TabularModel.from_lake(["SFG", "FFF"])
    q = np.zeros((model.n_states, model.n_actions))
    q[:, RIGHT] = 1.0  # two moves right: the goal
    shorter = long_episodes.long_episode_shares(model, q, 0.0, cap=1, bound=100)
    assert shorter["long"] == 1.0 and shorter["reached"] == 1.0 and shorter["going"] == 0.0
    at_k = long_episodes.long_episode_shares(model, q, 0.0, cap=2, bound=100)
    assert at_k["long"] == 0.0 and math.isnan(at_k["reached"])


@pytest.mark.parametrize("epsilon", [0.02, 0.3])
def test_a_leak_of_epsilon_over_two_a_move_gives_the_geometric_answer(epsilon):
    # From S of [SG, HH]: greedy left (the wall); exploring, right reaches and down falls,
    # each with ε/4, so an episode is still going after n moves with (1 - ε/2)^n, and what
    # ends, ends half at the goal and half in the hole.
    model = TabularModel.from_lake(["SG", "HH"])
    q = np.zeros((4, 4))
    q[0, LEFT] = 1.0
    cap, bound = 10, 1000
    got = long_episodes.long_episode_shares(model, q, epsilon, cap, bound)
    stay = 1 - epsilon / 2
    going = stay ** (bound - cap)
    assert got["long"] == pytest.approx(stay ** cap, rel=1e-12)
    assert got["going"] == pytest.approx(going, rel=1e-9, abs=1e-300)
    assert got["reached"] == pytest.approx((1 - going) / 2, rel=1e-12)
    assert got["fell"] == pytest.approx((1 - going) / 2, rel=1e-12)


def test_ties_are_broken_at_random_as_in_training():
    # An all-zero row: every action is greedy, so from S of [SG, HH] a quarter of the moves
    # reach, a quarter fall and half stay, whatever ε.
    model = TabularModel.from_lake(["SG", "HH"])
    for eps in (0.0, 0.5):
        got = long_episodes.long_episode_shares(model, np.zeros((4, 4)), eps, 3, 3)
        assert got["long"] == pytest.approx(0.5 ** 3, rel=1e-12)
        assert got["going"] == pytest.approx(1.0)


def _simulate(model, q, epsilon, cap, bound, episodes, seed):
    """The ε-greedy policy of ``q`` stepped in NumPy, all episodes at once (an independent
    check of the chain): outcome and length of each episode, at most ``bound`` moves."""
    rng = np.random.default_rng(seed)
    offered = np.where(model.valid, q, -np.inf)
    greedy = offered == offered.max(axis=1, keepdims=True)
    s = np.full(episodes, model.start_state)
    outcome = np.full(episodes, CONTINUE)
    length = np.zeros(episodes, dtype=int)
    alive = np.ones(episodes, bool)
    for _ in range(bound):
        if not alive.any():
            break
        idx = np.flatnonzero(alive)
        explore = rng.random(idx.size) < epsilon
        a = np.empty(idx.size, dtype=int)
        for j, i in enumerate(idx):
            choices = np.flatnonzero(model.valid[s[i]] if explore[j] else greedy[s[i]])
            a[j] = rng.choice(choices)
        slot = np.zeros(idx.size, dtype=int)  # deterministic lake: one outcome slot
        o = model.outcome[s[idx], a, slot]
        s[idx] = model.next_state[s[idx], a, slot]
        length[idx] += 1
        done = o != CONTINUE
        outcome[idx[done]] = o[done]
        alive[idx[done]] = False
    return outcome, length


def test_the_chain_agrees_with_a_simulation_of_the_policy_on_the_4x4_lake():
    model = TabularModel.from_lake("4x4")
    rng = np.random.default_rng(3)
    q = rng.integers(0, 3, size=(model.n_states, model.n_actions)).astype(float)  # ties
    eps, cap, bound, n = 0.2, 8, 60, 6000
    got = long_episodes.long_episode_shares(model, q, eps, cap, bound)
    outcome, length = _simulate(model, q, eps, cap, bound, n, seed=1)
    long = length > cap
    assert long.mean() == pytest.approx(got["long"], abs=4 * math.sqrt(0.25 / n))
    m = long.sum()
    assert m > 100
    for name, code in (("reached", GOAL), ("fell", FAIL), ("going", CONTINUE)):
        assert np.mean(outcome[long] == code) == pytest.approx(got[name],
                                                               abs=4 * math.sqrt(0.25 / m))


def test_bad_inputs_are_named():
    model = TabularModel.from_lake("4x4")
    with pytest.raises(ValueError, match="q: expected a \\(16, 4\\) table"):
        long_episodes.long_episode_shares(model, np.zeros((3, 4)), 0.1, 10)
    with pytest.raises(ValueError, match="epsilon: expected a number from 0 to 1"):
        long_episodes.long_episode_shares(model, np.zeros((16, 4)), 1.5, 10)
    with pytest.raises(ValueError, match="bound: expected at least the cap"):
        long_episodes.long_episode_shares(model, np.zeros((16, 4)), 0.1, 10, 5)


def test_final_epsilon_is_the_schedule_at_its_last_episode():
    row = {"run_id": "r", "episodes": 1000, "epsilon.kind": "exponential",
           "epsilon.start": 1.0, "epsilon.decay": 0.99, "epsilon.floor": 0.0,
           "epsilon.end": math.nan}
    assert long_episodes.final_epsilon(row) == pytest.approx(0.99 ** 999, rel=1e-12)
    row = {"run_id": "r", "episodes": 100, "epsilon.kind": "linear", "epsilon.start": 1.0,
           "epsilon.end": 0.05, "epsilon.episodes": 200.0}
    assert long_episodes.final_epsilon(row) == pytest.approx(1.0 + (0.05 - 1.0) * 99 / 200)
    assert long_episodes.final_epsilon({"episodes": 5}, [0.5, 0.25]) == 0.25
    with pytest.raises(ValueError, match="no final ε"):
        long_episodes.final_epsilon({"run_id": "x", "episodes": 5})


# --------------------------------------------------------------------------- the stable reading
def _trace(pattern: str) -> np.ndarray:
    """Outcomes from a string: g goal, h hole, c cut."""
    return np.array([{"g": GOAL, "h": FAIL, "c": CONTINUE}[ch] for ch in pattern], np.int8)


def test_the_sensitivity_table_is_episodes_to_plateau_per_seed():
    rng = np.random.default_rng(0)
    runs, outcomes = [], {}
    for algorithm in ("mc", "q_learning"):
        for seed in range(3):
            share = 0.5 + 0.2 * seed
            t = np.where(rng.random(600) < np.linspace(0.2, share + 0.3, 600), GOAL, FAIL)
            rid = f"{algorithm}-{seed}"
            runs.append({"run_id": rid, "lake": "4x4", "algorithm": algorithm,
                         "environment": "original", "seed": seed})
            outcomes[rid] = t.astype(np.int8)
    results = pd.DataFrame(runs)
    table = stable.sensitivity(results, outcomes)
    assert len(table) == 2 * len(stable.WINDOWS) * len(stable.LEVELS)
    for row in table.to_dict("records"):
        values = [episodes_to_plateau(outcomes[f"{row['algorithm']}-{s}"], row["window"],
                                      row["level"]) for s in range(3)]
        reached = [v for v in values if v is not None]
        assert row["never"] == 3 - len(reached)
        if reached:
            assert row["median"] == float(np.median(reached))
        else:
            assert math.isnan(row["median"])
        # the report's 4x4 rows: MC 1500, Q-learning 1000 (its Table 1 and Table 5)
        assert row["report"] == {"mc": 1500.0, "q_learning": 1000.0}[row["algorithm"]]


def test_a_trace_worked_out_by_hand():
    # 50 holes, then 950 goals: the plateau (the last 500 episodes) is 1; the window of 50
    # ending at episode i holds i - 50 goals, so it reaches q' × 50 from i = 50 + ceil(50 q')
    # on (episode 90 for q' 0.8, 95 for 0.9, 98 for 0.95); the falls bend at episode 50
    t = _trace("h" * 50 + "g" * 950)
    results = pd.DataFrame([{"run_id": "a", "lake": "4x4", "algorithm": "sarsa",
                             "environment": "valid", "seed": 0}])
    table = stable.sensitivity(results, {"a": t}, windows=(50,), levels=(0.8, 0.9, 0.95))
    assert list(table["median"]) == [90.0, 95.0, 98.0]
    assert list(table["never"]) == [0, 0, 0]
    assert list(table["change_point"]) == [50.0] * 3
    section = stable.section(table)
    assert section is not None and "90" in section.text() and "98" in section.text()


def test_no_stored_outcomes_no_section():
    results = pd.DataFrame([{"run_id": "a", "lake": "4x4", "algorithm": "mc",
                             "environment": "original", "seed": 0}])
    assert stable.sensitivity(results, {}).empty
    assert stable.section(stable.sensitivity(results, {})) is None


# --------------------------------------------------------------------------- the fitting
CALIBRATION = {
    "format": 1,
    "study": {"name": "calibration", "seeds": [1000, 1001, 1002, 1003], "step_cap": 1000},
    "statistic": "within the middle 95% of single runs (frozenlab.metrics.within_runs)",
    "headline": {"informative": 54,
                 "baseline": {"median": 4.5, "low": 1, "high": 9, "draws": 1000},
                 "ceiling": 27,
                 "unreachable": [{"lake": "10x10", "algorithm": "q_learning",
                                  "environment": "reshaped", "metric": "ratio_reaching"}]},
    "choices": [
        {"lake": "4x4", "algorithm": "mc", "setting": "episodes=3000,epsilon=linear:0.5",
         "score": 2.5, "runner_up": {"setting": "episodes=3000,epsilon=exp:0.99",
                                     "score": 2.75},
         "margin": 0.25, "chosen_share": 0.41, "identified": False,
         "near": ["episodes=3000,epsilon=exp:0.99", "episodes=10000,gamma=0.99"],
         "compatible": True, "cut_share_at_check": 0.0,
         "leave_one_out": [{"held_out": "valid", "setting": "episodes=10000,gamma=0.99",
                            "score": 1.125, "chosen_score": 0.875}]},
        {"lake": "10x10", "algorithm": "sarsa", "setting": "episodes=20000,gamma=1",
         "score": 7.375, "runner_up": {"setting": "episodes=20000,gamma=0.99", "score": 9.5},
         "margin": 2.125, "chosen_share": 0.93, "identified": True, "near": [],
         "compatible": False, "cut_share_at_check": 0.034, "leave_one_out": []},
    ],
    "not_comparable": [{"lake": "10x10", "algorithm": "mc",
                        "why": "no setting of the grid cuts at most 1% of episodes at a cap "
                               "of 10^4"}],
    "cap": {"chosen": 10000,
            "check": [{"lake": "4x4", "algorithm": "mc", "environment": "original",
                       "metric": "ratio_reaching", "at_cap": 0.86, "at_10x": 0.861,
                       "spread": 0.02, "converged": True},
                      {"lake": "10x10", "algorithm": "sarsa", "environment": "reshaped",
                       "metric": "ratio_falling", "at_cap": 0.2125, "at_10x": 0.3125,
                       "spread": 0.05, "converged": False}]},
}


def _numbers(value):
    """Every number in a JSON value (booleans aside)."""
    if isinstance(value, bool):
        return []
    if isinstance(value, int | float):
        return [value]
    if isinstance(value, dict):
        return [x for v in value.values() for x in _numbers(v)]
    if isinstance(value, list):
        return [x for v in value for x in _numbers(v)]
    return []


def _shown(x) -> list[str]:
    """How the section may print a number: as it is (a seed), thousands separated, or as a
    percent."""
    plain = f"{x:,}" if isinstance(x, int) else f"{x:.4g}"
    return [str(x), plain, f"{100 * x:.3g}%"]


def test_every_number_of_the_calibration_file_appears_in_the_section():
    section = fitting.section(CALIBRATION)
    assert section is not None and section.data is CALIBRATION
    text = section.text()
    for x in _numbers(CALIBRATION):
        assert any(s in text for s in _shown(x)), (x, _shown(x))
    for c in CALIBRATION["choices"]:
        assert c["setting"] in text and c["runner_up"]["setting"] in text
        assert all(n in text for n in c["near"])
    assert "10^4" in text and "1 of 2 checked numbers do not" in text


def test_choices_say_identified_and_compatible_per_row():
    section = fitting.section(CALIBRATION)
    assert section is not None
    table = next(b for b in section.blocks if getattr(b, "caption", None) == "Choices")
    rows = {r[0]: dict(zip(table.head, r, strict=True)) for r in table.rows}
    assert rows["4x4"]["identified"] == "no" and rows["4x4"]["compatible"] == "yes"
    assert rows["10x10"]["identified"] == "yes" and rows["10x10"]["compatible"] == "no"
    assert rows["10x10"]["cut at the check"] == "3.4%"
    assert rows["4x4"]["chosen in resamples"] == "41%"


def test_no_calibration_file_no_section():
    assert fitting.section(None) is None


def test_a_calibration_of_another_format_is_one_line():
    with pytest.raises(ValueError, match="^calibration.format: expected 1, got 2$"):
        fitting.section({**CALIBRATION, "format": 2})
    with pytest.raises(ValueError, match="^calibration.choices: expected a list, got 3$"):
        fitting.section({**CALIBRATION, "choices": 3})


def test_only_the_builtin_report_study_shows_the_fitting(tmp_path):
    import json

    from frozenlab.study import builtin_study_path, read_study

    with fitting.resources.as_file(builtin_study_path("report")) as path:
        study = read_study(path)
    (tmp_path / "study.json").write_text(json.dumps(study.to_dict()))
    assert fitting.is_builtin_report(tmp_path)
    other = study.to_dict()
    other["fingerprint"] = "0" * 16  # a study named report, with other cells
    (tmp_path / "study.json").write_text(json.dumps(other))
    assert not fitting.is_builtin_report(tmp_path)
    assert not fitting.is_builtin_report(tmp_path / "missing")
