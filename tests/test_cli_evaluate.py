"""``frozenlab evaluate``: a saved policy's exact success probability and value on variants of
its lake, against a 2x2 lake worked by hand and against Gymnasium's own FrozenLake dynamics
solved with numpy; bad input is one line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from gymnasium.envs.toy_text.frozen_lake import FrozenLakeEnv

from frozenlab.cli import main
from frozenlab.training import TrainingResult
from helpers import one_line_error, snapshot

LEFT, DOWN, RIGHT, UP = range(4)  # Gymnasium's action numbers


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A Q-learning policy saved on the 2x2 lake S F / H G (γ 0.9): right, then down."""
    folder = tmp_path_factory.mktemp("tiny")
    lake = folder / "tiny.txt"
    lake.write_text("SF\nHG\n")
    path = folder / "tiny.npz"
    assert main(["train", "-a", "q-learning", "--map", str(lake), "-n", "200", "--gamma", "0.9",
                 "--save", str(path), "--json"]) == 0
    policy = TrainingResult.load(path).greedy_policy()
    assert (policy[0], policy[1]) == (RIGHT, DOWN)  # the hand-worked case below needs it
    return path


@pytest.fixture(scope="module")
def four(tmp_path_factory):
    """A Q-learning policy saved on the 4x4 lake (γ 0.99)."""
    path = tmp_path_factory.mktemp("four") / "q4.npz"
    assert main(["train", "-a", "q-learning", "-n", "3000", "--save", str(path), "--json"]) == 0
    return path


def _evaluate(capsys, *args) -> dict:
    assert main(["evaluate", *map(str, args), "--json"]) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def _by_hand(p: float, gamma: float, goal: float, hole: float, step: float):
    """Right from S, down from F on S F / H G with slip p (sideways p/2 each way): success and
    value of the start, the two linear equations of each solved by hand (Cramer's rule).

    From S (right): 1-p to F, p/2 up into the wall (stay at S), p/2 down into the hole.
    From F (down): 1-p to the goal, p/2 left to S, p/2 right into the wall (stay at F)."""
    q, h = 1.0 - p, p / 2.0
    # success: x_S = q x_F + h x_S;  x_F = q + h x_S + h x_F
    det = (1 - h) * (1 - h) - q * h
    x_s = q * q / det
    # value: v_S = h·hole + q·step + γ (q v_F + h v_S) + h·step ... by outcome:
    #   S: q → F (step), h → S (step), h → hole (hole)
    #   F: q → goal (goal), h → S (step), h → F (step)
    a11, a12, b1 = 1 - gamma * h, -gamma * q, q * step + h * step + h * hole
    a21, a22, b2 = -gamma * h, 1 - gamma * h, q * goal + h * step + h * step
    v_s = (b1 * a22 - a12 * b2) / (a11 * a22 - a12 * a21)
    return x_s, v_s


@pytest.mark.parametrize("slip", [0.0, 0.2, 0.5])
@pytest.mark.parametrize("rewards,scheme", [(None, (1.0, -1.0, 0.0)),
                                            ("reshaped", (10.0, -1.0, -0.01)),
                                            ("5,-2,-0.5", (5.0, -2.0, -0.5))])
def test_the_2x2_lake_by_hand(tiny, capsys, slip, rewards, scheme):
    args = ["--policy", tiny, "--slip", slip] + (["--rewards", rewards] if rewards else [])
    got = _evaluate(capsys, *args)
    assert got["gamma"] == 0.9  # from the file
    success, value = _by_hand(slip, 0.9, *scheme)
    assert got["success_probability"] == pytest.approx(success, abs=1e-12)
    assert got["value_start"] == pytest.approx(value, abs=1e-12)
    if slip == 0.0:  # deterministic: two moves, the second onto the goal
        assert success == 1.0 and value == pytest.approx(scheme[2] + 0.9 * scheme[0])
    # γ given replaces the file's
    again = _evaluate(capsys, *args, "--gamma", 0.5)
    assert again["value_start"] == pytest.approx(_by_hand(slip, 0.5, *scheme)[1], abs=1e-12)
    assert again["success_probability"] == got["success_probability"]


def _gymnasium_exact(rows, policy, slip, rewards, gamma):
    """Success probability and value of ``policy`` from Gymnasium's own transition table of
    FrozenLake (``success_rate`` = 1 - slip, ``reward_schedule`` = rewards), by dense numpy
    solves of x = p_goal + P x (on the states that can reach the goal) and v = r + γ P v on
    the non-terminal states."""
    env = FrozenLakeEnv(desc=list(rows), is_slippery=slip > 0, success_rate=1.0 - slip,
                        reward_schedule=rewards)
    flat = "".join(rows)
    n = len(flat)
    live = [s for s in range(n) if flat[s] not in "HG"]
    index = {s: i for i, s in enumerate(live)}
    P = np.zeros((len(live), len(live)))
    p_goal = np.zeros(len(live))
    r = np.zeros(len(live))
    for s in live:
        for prob, nxt, reward, terminated in env.unwrapped.P[s][int(policy[s])]:
            r[index[s]] += prob * reward
            if terminated:
                p_goal[index[s]] += prob * (flat[nxt] == "G")
            else:
                P[index[s], index[nxt]] += prob
    # success: 0 where the goal cannot be reached (a cycle, say); elsewhere the chain is
    # transient and I - P invertible
    can = p_goal > 0
    while True:
        more = can | (P[:, can].sum(axis=1) > 0)
        if (more == can).all():
            break
        can = more
    x = np.zeros(len(live))
    x[can] = np.linalg.solve(np.eye(can.sum()) - P[np.ix_(can, can)], p_goal[can])
    v = np.linalg.solve(np.eye(len(live)) - gamma * P, r)
    return x[index[0]], v[index[0]]


@pytest.mark.parametrize("slip", [0.0, 0.1, 0.3, 2 / 3])
@pytest.mark.parametrize("other_map", [False, True])
def test_the_4x4_lake_against_gymnasium(four, capsys, tmp_path, slip, other_map):
    rows = ["SFFF", "FHFH", "FFFH", "HFFG"]
    args = ["--policy", four, "--slip", slip, "--rewards", "reshaped"]
    if other_map:
        rows = ["SFFF", "FFFH", "FHFF", "HFFG"]
        (tmp_path / "other.txt").write_text("\n".join(rows) + "\n")
        args += ["--map", tmp_path / "other.txt"]
    got = _evaluate(capsys, *args)
    assert got["map"] == rows
    policy = TrainingResult.load(four).greedy_policy()
    assert got["policy"] == policy.tolist()
    success, value = _gymnasium_exact(rows, policy, slip, (10.0, -1.0, -0.01), 0.99)
    assert got["success_probability"] == pytest.approx(success, abs=1e-9)
    assert got["value_start"] == pytest.approx(value, abs=1e-9)
    assert got["success_probability"] <= got["optimal_success_probability"] + 1e-12
    assert got["value_start"] <= got["optimal_value_start"] + 1e-9


def test_the_policys_own_lake_gives_its_training_summary(four, capsys):
    got = _evaluate(capsys, "--policy", four)
    summary = TrainingResult.load(four).summary()
    assert got["slip"] == 0.0 and got["gamma"] == 0.99
    assert got["success_probability"] == summary["success_probability"]
    assert got["value_start"] == pytest.approx(summary["value_start"])
    assert got["optimal_value_start"] == pytest.approx(summary["optimal_value_start"])
    assert got["expected_steps"] == summary["final_path_length"]
    assert main(["evaluate", "--policy", str(four), "--slip", "0.2"]) == 0
    text = capsys.readouterr().out
    assert "success probability" in text and "slip 0.2" in text


@pytest.mark.parametrize("args,needle", [
    (["--map", "8x8"], "--map '8x8': the lake is 8x8, but the policy's lake is 4x4"),
    (["--map", "10x10"], "the lake is 10x10"),
    (["--map", "{tmp}/missing.txt"], "--map"),
    (["--slip", "1.5"], "--slip 1.5: expected a probability in [0, 1]"),
    (["--slip", "nan"], "--slip nan"),
    (["--gamma", "2"], "--gamma 2.0: expected a number in [0, 1]"),
    (["--rewards", "big"], "--rewards 'big'"),
    (["--rewards", "1,2"], "--rewards '1,2'"),
    (["--actions", "some"], "--actions 'some': expected all or valid"),
])
def test_bad_input_is_one_line(four, capsys, tmp_path, args, needle):
    before = snapshot(tmp_path)
    argv = ["evaluate", "--policy", str(four), *(a.format(tmp=tmp_path) for a in args)]
    assert main(argv) != 0
    assert needle in one_line_error(capsys.readouterr().err)
    assert snapshot(tmp_path) == before


def test_a_bad_policy_file_is_one_line(tmp_path, capsys):
    text = tmp_path / "notes.npz"
    text.write_text("not a result\n")
    for argv, needle in ((["evaluate"], "Missing option '--policy'"),
                         (["evaluate", "--policy", str(tmp_path / "none.npz")], "no such file"),
                         (["evaluate", "--policy", str(text)], "not a training result")):
        assert main(argv) != 0
        assert needle in one_line_error(capsys.readouterr().err)


def test_a_policy_into_a_hole_or_a_wall(tiny, capsys, tmp_path):
    """On other 2x2 lakes: the policy's first move into a hole (success 0, value -1); and a
    start where the policy walks into a wall forever (success 0, value 0 for γ < 1, none at
    all for γ = 1: JSON null, never a number)."""
    hole = tmp_path / "hole.txt"
    hole.write_text("SH\nFG\n")  # right from S is now a hole
    got = _evaluate(capsys, "--policy", tiny, "--map", hole, "--gamma", 1)
    assert (got["success_probability"], got["value_start"]) == (0.0, -1.0)
    assert got["optimal_success_probability"] == 1.0  # down, then right
    policy = TrainingResult.load(tiny).greedy_policy()
    assert policy[2] in (LEFT, DOWN)  # the hole of training: a move off the grid
    wall = tmp_path / "wall.txt"
    wall.write_text("GF\nSF\n")  # the start is where the hole was
    got = _evaluate(capsys, "--policy", tiny, "--map", wall, "--gamma", 1)
    assert got["success_probability"] == 0.0 and got["value_start"] is None
    assert got["expected_steps"] is None
    assert _evaluate(capsys, "--policy", tiny, "--map", wall)["value_start"] == 0.0


def test_an_optimal_policy_is_100_percent_of_the_optimum(tmp_path, capsys):
    """Issue 19 (found 7): the exact solve of an optimal policy and the optimum's iteration
    from 0 differ in about the 12th digit, which printed 100.00000000286694. On Gymnasium's 8x8
    lake with slip 0.2 the policy greedy on the optimum's success probabilities reaches the
    goal surely; `frozenlab evaluate` and `train()`'s summary both say 100 for it."""
    from dataclasses import replace

    from frozenlab.model import CONTINUE, GOAL, TabularModel
    from frozenlab.planning import evaluate_policy, optimal_success_probability
    from frozenlab.training import train

    model = TabularModel.from_lake("8x8", slip=0.2)
    best, x = optimal_success_probability(model)
    ahead = (model.outcome == GOAL) + (model.outcome == CONTINUE) * x[model.next_state]
    q = np.where(model.valid, (model.prob * ahead).sum(axis=2), -np.inf)
    policy = model.greedy_policy(q)
    raw = 100.0 * evaluate_policy(model, policy, 0.99).success_start / best
    assert raw != 100.0 and abs(raw - 100.0) < 1e-6  # the case: the two solves differ

    run = train("q_learning", "8x8", episodes=1, slip=0.2, seed=0)
    result = replace(run, q=np.where(np.isfinite(q), q, 0.0))
    assert np.array_equal(result.greedy_policy(), policy)
    assert result.summary()["pct_of_optimum"] == 100.0
    path = result.save(tmp_path / "optimal.npz")
    assert _evaluate(capsys, "--policy", path)["pct_of_optimum"] == 100.0
    assert main(["evaluate", "--policy", str(path)]) == 0
    assert "100%" in capsys.readouterr().out


def test_a_variant_that_does_not_offer_the_trained_action(tmp_path, capsys):
    """With --actions valid a state may not offer the trained greedy action (a move off the
    grid): the policy there is the best offered action by the saved Q table, as the variant's
    own greedy rule picks it, evaluated exactly, and a note says in how many states (review of
    issue 19: the wall moves became self-loops and the success silently 0)."""
    from frozenlab.model import TabularModel
    from frozenlab.planning import evaluate_policy
    from frozenlab.training import train

    run = train("sarsa", "8x8", episodes=4000, seed=3, slip=0.2)
    path = run.save(tmp_path / "s8.npz")
    valid = TabularModel.from_lake("8x8", slip=0.2, actions="valid")
    expected = valid.greedy_policy(run.q)
    changed = int((expected != run.greedy_policy()).sum())
    assert changed > 0  # the case: the trained policy moves into the edge somewhere
    assert all(valid.valid[s, a] for s, a in enumerate(expected) if not valid.terminal[s])
    assert main(["evaluate", "--policy", str(path), "--actions", "valid", "--json"]) == 0
    out = capsys.readouterr()
    got = json.loads(out.out)
    assert got["policy"] == expected.tolist()
    assert got["states_not_offering_the_trained_action"] == changed
    assert got["success_probability"] == pytest.approx(
        evaluate_policy(valid, expected, 0.99).success_start, abs=1e-12)
    assert out.err == (f"frozenlab: note: in {changed} states this lake does not offer the "
                       "policy's trained action (a move off the grid); there it takes the best "
                       "offered action by its Q table\n")
    assert main(["evaluate", "--policy", str(path), "--json"]) == 0  # its own lake: no note
    own = capsys.readouterr()
    assert own.err == "" and json.loads(own.out)["states_not_offering_the_trained_action"] == 0
