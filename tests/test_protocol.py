"""The report's protocol: ``max_steps=None`` means no step limit (an episode ends only at the goal
or in a hole) and a safety cap ``step_cap`` cuts an episode that never ends. Cut episodes are
counted (``episodes_cut``, ``ratio_cut``); with none cut, reaching + falling = 1 exactly. In
``train()``, the Gymnasium env, the command line and studies; ordinary step limits unchanged."""

from __future__ import annotations

import hashlib
import json
import textwrap

import gymnasium as gym
import numpy as np
import pytest

from frozenlab import FrozenLakeEnv, TabularModel, plain, train
from frozenlab.algorithms import ALGORITHMS
from frozenlab.cli import main
from frozenlab.model import CONTINUE, FAIL, GOAL
from frozenlab.schedules import Schedule
from frozenlab.step_limit import DEFAULT_STEP_CAP, MAX_EPISODE_STEPS, StepLimit, check_step_limit
from frozenlab.study.compute import compute_result
from frozenlab.study.config import StudyError, parse_study, read_study, run_id, train_kwargs
from frozenlab.study.runner import run_study
from frozenlab.study.store import load_results, load_run
from helpers import one_line_error, write_study

TIMING = ("elapsed_seconds", "steps_per_second")


def _stable(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING}


def _same_run(a, b) -> None:
    np.testing.assert_array_equal(a.q, b.q)
    for name in ("outcomes", "lengths", "returns", "greedy_lengths"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def trap(n_states: int = 2) -> TabularModel:
    """A start state whose one action bumps into a wall (stays put, reward 0) and a goal that
    nothing reaches: every episode runs until something cuts it."""
    S, A, K = n_states, 1, 1
    ns = np.zeros((S, A, K), dtype=np.int64)
    ns[1:, 0, 0] = np.arange(1, S)
    o = np.zeros((S, A, K), dtype=np.int8)
    o[1:, 0, 0] = GOAL  # the goal's absorbing self-loop
    kind = np.zeros(S, dtype=np.int8)
    kind[1:] = 1
    start = np.zeros(S)
    start[0] = 1.0
    return TabularModel(ns, np.ones((S, A, K)), np.zeros((S, A, K)), o,
                        np.ones((S, A), dtype=np.int64), np.ones((S, A), dtype=bool), start, kind,
                        name="trap")


# --------------------------------------------------------------------------- train()
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_no_cap_hit_reaching_plus_falling_is_one(algorithm):
    # the report's 4x4 length and schedules (train()'s defaults); seed 0 meets no cap
    r = train(algorithm, "4x4", episodes=3000, seed=0, max_steps=None)
    s = r.summary()
    assert r.config["max_steps"] is None and r.config["step_cap"] == DEFAULT_STEP_CAP == 100_000
    assert s["max_steps"] is None and s["step_cap"] == DEFAULT_STEP_CAP
    assert set(np.unique(r.outcomes)) <= {GOAL, FAIL} and r.lengths.max() < DEFAULT_STEP_CAP
    assert s["episodes_cut"] == 0 and s["ratio_cut"] == 0.0 == s["ratio_timeout"]
    assert s["ratio_reaching"] + s["ratio_falling"] == 1.0  # exactly
    assert s["ratio_reaching"] == np.count_nonzero(r.outcomes == GOAL) / 3000
    # The protocol is the kernel with the cap as its limit: the same bits as that limit.
    _same_run(r, train(algorithm, "4x4", episodes=3000, seed=0, max_steps=DEFAULT_STEP_CAP))
    assert "step_cap" not in train(algorithm, "4x4", episodes=5, max_steps=100).config


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_a_wall_bumper_is_cut_at_the_cap_every_episode(algorithm):
    r = train(algorithm, trap(), episodes=7, seed=1, max_steps=None, step_cap=321, epsilon=0.0)
    s = r.summary()
    assert r.outcomes.tolist() == [CONTINUE] * 7 and r.lengths.tolist() == [321] * 7
    assert s["episodes_cut"] == 7 and s["ratio_cut"] == 1.0 and s["steps"] == 7 * 321
    assert s["ratio_reaching"] == s["ratio_falling"] == 0.0
    assert s["max_steps"] is None and s["step_cap"] == 321
    # under an ordinary limit the same episodes are cut by it, and say so
    limited = train(algorithm, trap(), episodes=7, seed=1, max_steps=321, epsilon=0.0).summary()
    assert limited["episodes_cut"] == 7 and limited["max_steps"] == 321
    assert limited["step_cap"] is None


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_cut_count_equals_the_reference_learner(algorithm):
    # No reward at the goal: once ε is small the learner wanders among equal values and bumps
    # into walls, so some episodes end and others meet the cap. frozenlab.plain (plain Python,
    # its own random stream) runs the same episodes with the cap as its step limit.
    model = TabularModel.from_lake("4x4", rewards=(0.0, -1.0, 0.0))
    eps, alpha, cap, n = (1.0, 0.0, 150), (0.5, 0.5, 1), 40, 300
    r = train(algorithm, model, episodes=n, seed=5, gamma=0.9, epsilon=Schedule.linear(*eps),
              alpha=Schedule.linear(*alpha), q_init=0.0, max_steps=None, step_cap=cap)
    epsilons = [eps[1] if k >= eps[2] else eps[0] + (eps[1] - eps[0]) * (k / eps[2])
                for k in range(n)]
    box = plain.learn(algorithm, model, episodes=n, seed=5, gamma=0.9, epsilon=epsilons,
                      alpha=alpha[0], max_steps=cap, q_init=0.0)
    outcomes, lengths = box.outcomes, box.lengths
    np.testing.assert_array_equal(r.outcomes, outcomes)
    cut = int(np.count_nonzero(outcomes == 0))
    assert 0 < cut < n and np.all(lengths[outcomes == 0] == cap)
    s = r.summary()
    assert s["episodes_cut"] == cut and s["ratio_cut"] == cut / n == s["ratio_timeout"]
    assert s["ratio_reaching"] + s["ratio_falling"] + s["ratio_cut"] == pytest.approx(1.0)
    assert s["ratio_reaching"] + s["ratio_falling"] < 1.0


def test_monte_carlo_buffers_hold_a_capped_episode():
    # MC keeps an episode in step_cap-long arrays; an episode of exactly the cap fits.
    r = train("mc", trap(), episodes=2, seed=0, q_init=0.0, max_steps=None, step_cap=5000)
    assert r.lengths.tolist() == [5000, 5000] and r.q[0, 0] == 0.0


@pytest.mark.parametrize("kwargs, needle", [
    ({"max_steps": 0}, "max_steps: expected an integer from 1 to"),
    ({"max_steps": -5}, "max_steps: expected an integer from 1 to"),
    ({"max_steps": "never"}, 'max_steps: expected an integer from 1 to 10000000, "none" (no '
                             'step limit) or "default", got \'never\''),
    ({"max_steps": 2.5}, "max_steps: expected"),
    ({"max_steps": True}, "max_steps: expected"),
    ({"max_steps": MAX_EPISODE_STEPS + 1}, "max_steps: expected"),
    ({"max_steps": None, "step_cap": -1}, "step_cap: expected an integer from 1 to"),
    ({"max_steps": None, "step_cap": 0}, "step_cap: expected an integer from 1 to"),
    ({"max_steps": None, "step_cap": "lots"}, "step_cap: expected"),
    ({"max_steps": 100, "step_cap": 500},
     'step_cap: applies only without a step limit (max_steps "none"), got 500 with max_steps 100'),
    ({"step_cap": 500}, "step_cap: applies only without a step limit"),
])
def test_bad_limits_give_one_clear_line(kwargs, needle):
    with pytest.raises(ValueError) as info:
        train("q_learning", "4x4", episodes=5, **kwargs)
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_none_as_text_and_the_default():
    assert train("sarsa", "4x4", episodes=5, max_steps="none").config["max_steps"] is None
    assert train("sarsa", "4x4", episodes=5).config["max_steps"] == 100
    assert train("sarsa", "10x10", episodes=5, max_steps="default").config["max_steps"] == 200


# --------------------------------------------------------------------------- the one reader
@pytest.mark.parametrize("value, expected", [
    (50, StepLimit(50)),
    (np.int32(7), StepLimit(7)),
    (MAX_EPISODE_STEPS, StepLimit(MAX_EPISODE_STEPS)),
    (None, StepLimit(None, DEFAULT_STEP_CAP)),
    ("none", StepLimit(None, DEFAULT_STEP_CAP)),
    (" None ", StepLimit(None, DEFAULT_STEP_CAP)),
])
def test_check_step_limit_reads_every_form(value, expected):
    limit = check_step_limit(value)
    assert limit == expected and type(limit.max_steps) in (int, type(None))
    max_steps, step_cap = limit  # unpacks as a run config's two keys
    assert (max_steps, step_cap) == tuple(expected)


def test_check_step_limit_default_is_the_callers():
    assert check_step_limit("default", default=StepLimit(200)) == StepLimit(200)
    assert check_step_limit(" Default", default=StepLimit(None, 500)) == StepLimit(None, 500)
    assert check_step_limit("default", 9, default=StepLimit(None, 500)) == StepLimit(None, 9)
    with pytest.raises(ValueError, match="step_cap: applies only without a step limit"):
        check_step_limit("default", 9, default=StepLimit(200))
    with pytest.raises(ValueError) as info:  # a caller without a default (a study file)
        check_step_limit("default", names=("lakes[0].max_steps", "step_cap"))
    assert str(info.value) == ('lakes[0].max_steps: expected an integer from 1 to 10000000 or '
                               '"none" (no step limit), got \'default\'')


def test_step_limit_moves_and_label():
    assert (StepLimit(50).moves, StepLimit(50).label) == (50, "50")
    assert (StepLimit(None, 300).moves, StepLimit(None, 300).label) == (300, "none")


def test_one_bound_for_train_the_env_studies_and_the_command_line(capsys):
    too_many = MAX_EPISODE_STEPS + 1
    needle = f"expected an integer from 1 to {MAX_EPISODE_STEPS}"
    for make in (lambda **kw: train("q_learning", "4x4", episodes=5, **kw), FrozenLakeEnv):
        for kwargs in ({"max_steps": too_many}, {"max_steps": None, "step_cap": too_many}):
            with pytest.raises(ValueError, match=needle):
                make(**kwargs)
    for text in (f"max_steps = {too_many}", f"max_steps = 'none'\nstep_cap = {too_many}"):
        with pytest.raises(StudyError, match=needle):
            parse_study(f"seeds = 1\nalgorithms = 'sarsa'\nepisodes = 5\n{text}\n"
                        "lakes = ['4x4']\n")
    assert main(["train", "-n", "5", "--max-steps", str(too_many)]) != 0
    assert needle in one_line_error(capsys.readouterr().err)
    # the bound itself is accepted: an episode ends at the goal or in a hole long before it
    assert train("q_learning", "4x4", episodes=5, max_steps=MAX_EPISODE_STEPS).config[
        "max_steps"] == MAX_EPISODE_STEPS


# --------------------------------------------------------------------------- the env
def test_env_without_a_limit_truncates_only_at_the_cap():
    env = FrozenLakeEnv(max_steps=None, step_cap=25)
    assert env.max_steps is None and env.step_cap == 25
    env.reset(seed=0)
    for _ in range(24):  # left from the top-left corner: into the wall, forever
        assert env.step(0)[1:4] == (0.0, False, False)
    assert env.step(0)[2:4] == (False, True) and env.outcome == "timeout" and env.steps == 25
    env.reset(seed=0)
    for a in (1, 1, 2, 1, 2):  # the shortest path ends the episode, not truncated
        assert env.step(a)[2:4] == (False, False)
    assert env.step(2)[2:4] == (True, False)


def test_env_default_cap_is_the_documented_one():
    env = FrozenLakeEnv(max_steps=None)
    assert env.max_steps is None and env.step_cap == DEFAULT_STEP_CAP
    env.reset(seed=0)
    truncated = [env.step(3)[3] for _ in range(DEFAULT_STEP_CAP)]  # up: the wall
    assert not any(truncated[:-1]) and truncated[-1]
    default = FrozenLakeEnv()
    assert default.max_steps == 100 and default.step_cap is None


def test_gym_make_without_a_limit_and_train_on_it():
    env = gym.make("frozenlab/FrozenLake-v0", max_steps=None, step_cap=500)
    assert env.spec is not None and env.spec.max_episode_steps is None
    assert env.unwrapped.max_steps is None  # type: ignore[attr-defined]
    r = train("q_learning", env, episodes=50, seed=0)
    assert r.config["max_steps"] is None and r.config["step_cap"] == 500
    # a TimeLimit on top is an ordinary limit
    r = train("q_learning", gym.make("frozenlab/FrozenLake-v0", max_steps=None,
                                     max_episode_steps=50), episodes=5, seed=0)
    assert r.config["max_steps"] == 50 and "step_cap" not in r.config


@pytest.mark.parametrize("kwargs, needle", [
    ({"max_steps": 0}, "max_steps: expected"),
    ({"max_steps": "never"}, "max_steps: expected"),
    ({"max_steps": None, "step_cap": -3}, "step_cap: expected"),
    ({"max_steps": 10, "step_cap": 5}, "step_cap: applies only"),
])
def test_env_bad_limits(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        FrozenLakeEnv(**kwargs)


# --------------------------------------------------------------------------- command line
def test_cli_max_steps_none(capsys):
    args = ["train", "-a", "sarsa", "--map", "10x10", "-n", "300", "--seed", "2"]
    assert main([*args, "--max-steps", "none", "--step-cap", "60", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    direct = train("sarsa", "10x10", episodes=300, seed=2, max_steps=None, step_cap=60).summary()
    assert _stable(printed) == _stable(direct)
    assert printed["max_steps"] is None and printed["step_cap"] == 60
    assert printed["episodes_cut"] == np.count_nonzero(
        train("sarsa", "10x10", episodes=300, seed=2, max_steps=60).outcomes == CONTINUE) > 0
    assert main([*args, "--max-steps", "none"]) == 0
    text = capsys.readouterr().out
    assert "no step limit, cut at 100,000 moves" in text and "ratio of cut episodes" in text


@pytest.mark.parametrize("args, needle", [
    (["--max-steps", "0"], "--max-steps: expected an integer from 1 to 10000000 or \"none\" "
                           "(no step limit), got 0"),
    (["--max-steps", "-4"], "--max-steps: expected an integer from 1 to 10000000 or \"none\" "
                            "(no step limit), got -4"),
    (["--max-steps", "never"], "--max-steps: expected an integer from 1 to 10000000 or \"none\" "
                               "(no step limit), got 'never'"),
    (["--max-steps", "10000001"], "--max-steps: expected an integer from 1 to 10000000"),
    (["--max-steps", "none", "--step-cap", "-5"],
     "--step-cap: expected an integer from 1 to 10000000, got -5"),
    (["--max-steps", "none", "--step-cap", "0"], "--step-cap: expected an integer from 1"),
    (["--step-cap", "50"], '--step-cap: applies only without a step limit (--max-steps "none"), '
                           "got 50 without --max-steps"),
    (["--max-steps", "80", "--step-cap", "50"],
     '--step-cap: applies only without a step limit (--max-steps "none"), got 50 with '
     "--max-steps 80"),
])
def test_cli_bad_limits_one_line(args, needle, capsys):
    assert main(["train", "-n", "5", *args]) != 0
    assert needle in one_line_error(capsys.readouterr().err)


# --------------------------------------------------------------------------- studies
STUDY = textwrap.dedent("""
    name = "protocol"
    seeds = 2
    algorithms = ["mc", "q_learning"]
    step_cap = 300
    [[lakes]]
    map = "4x4"
    episodes = 200
    max_steps = [50, "none"]
    [[lakes]]
    map = "10x10"
    episodes = 100
    max_steps = "none"
    step_cap = 150
""")


def test_study_max_steps_none_and_step_cap():
    s = parse_study(STUDY)
    assert [x["setting"] for x in s.settings_of("4x4", "mc")] == ["max_steps=50", "max_steps=none"]
    assert s.settings_of("4x4", "mc")[1]["values"] == {"max_steps": "none"}
    assert s.settings_of("10x10", "mc")[0]["setting"] == "default"  # not an axis there
    cells = {(c["lake"], c["algorithm"], c["setting"]): c for c in s.cells}
    limited = cells["4x4", "mc", "max_steps=50"]
    assert limited["max_steps"] == 50 and "step_cap" not in limited
    assert cells["4x4", "mc", "max_steps=none"]["max_steps"] is None
    assert cells["4x4", "mc", "max_steps=none"]["step_cap"] == 300  # the top level's
    assert cells["10x10", "q_learning", "default"]["step_cap"] == 150  # the lake's own
    assert s.lakes[0]["max_steps"] == [50, "none"] and s.lakes[1]["step_cap"] == 150
    # study.json round trip: the same cells and ids
    again = type(s).from_dict(json.loads(json.dumps(s.to_dict())))
    assert [run_id(r) for r in again.runs] == [run_id(r) for r in s.runs]
    # a run is train() with its stored kwargs, under the protocol
    run = next(r for r in s.runs if r["max_steps"] is None)
    result = train(**train_kwargs(run))
    assert result.config["max_steps"] is None and result.config["step_cap"] == 300
    _same_run(compute_result(run), result)


def test_study_defaults_to_the_documented_cap():
    s = parse_study("seeds = 1\nalgorithms = 'sarsa'\nepisodes = 5\nmax_steps = 'none'\n"
                    "lakes = ['4x4']\n")
    assert s.cells[0]["max_steps"] is None and s.cells[0]["step_cap"] == DEFAULT_STEP_CAP


def test_a_limited_config_hashes_as_before():
    # Run ids of configs without the new keys are those of the commit before them: a corpus
    # study with a max_steps axis, its ids hashed here (16 hex digits each).
    s = read_study("tests/corpus/studies/ok_grid_lake_axes.toml")
    ids = "\n".join(run_id(r) for r in s.runs)
    assert all("step_cap" not in c for c in s.cells)
    assert hashlib.sha256(ids.encode()).hexdigest()[:16] == EXPECTED_GRID_LAKE_AXES_IDS


#: sha256 of the run ids of tests/corpus/studies/ok_grid_lake_axes.toml, computed before
#: max_steps = "none" existed.
EXPECTED_GRID_LAKE_AXES_IDS = "c7e704408c067b67"


@pytest.mark.parametrize("text, expected", [
    ("max_steps = 'never'\nlakes = ['4x4']\n",
     'max_steps: expected an integer from 1 to 10000000 or "none" (no step limit), got '
     "'never'"),
    ("max_steps = [100, 'none', 'none']\nlakes = ['4x4']\n",
     "max_steps[2]: value none given twice (also at [1]); each value of a grid must differ"),
    ("max_steps = 0\nlakes = ['4x4']\n",
     'max_steps: expected an integer from 1 to 10000000 or "none" (no step limit), got 0'),
    ("max_steps = 'none'\nstep_cap = -3\nlakes = ['4x4']\n",
     "step_cap: expected an integer from 1 to 10000000, got -3"),
    ("max_steps = 'none'\nstep_cap = 'big'\nlakes = ['4x4']\n",
     "step_cap: expected an integer from 1 to 10000000, got 'big'"),
    ("step_cap = 300\nlakes = ['4x4']\n",
     'step_cap: applies only where max_steps = "none" (no step limit), and no lake has it'),
    ("max_steps = 100\n[[lakes]]\nmap = '4x4'\nstep_cap = 30\n",
     'lakes[0].step_cap: applies only where max_steps = "none" (no step limit); this lake\'s '
     'max_steps has no "none"'),
])
def test_study_bad_limits(text, expected):
    with pytest.raises(StudyError) as info:
        parse_study("seeds = 1\nalgorithms = 'sarsa'\nepisodes = 5\n" + text)
    assert info.value.errors == [expected]
    assert "\n" not in str(info.value)


def test_a_study_under_the_protocol_runs_and_stores_its_cuts(tmp_path):
    text = textwrap.dedent("""
        name = "cuts"
        seeds = 2
        algorithms = ["sarsa"]
        [[lakes]]
        map = "10x10"
        episodes = 300
        max_steps = [60, "none"]
        step_cap = 60
    """)
    study = read_study(write_study(tmp_path, text))
    run_study(study, tmp_path / "out", workers=1, notice=lambda line: None)
    df = load_results(tmp_path / "out")
    limited = df[df["setting"] == "max_steps=60"].sort_values("seed")
    protocol = df[df["setting"] == "max_steps=none"].sort_values("seed")
    assert protocol["max_steps"].isna().all() and (protocol["step_cap"] == 60).all()
    assert limited["step_cap"].isna().all()
    # the same episodes (cap 60 = limit 60), reported as cut under either protocol
    assert protocol["episodes_cut"].tolist() == limited["episodes_cut"].tolist()
    assert (protocol["episodes_cut"] > 0).all()
    assert protocol["ratio_cut"].tolist() == protocol["ratio_timeout"].tolist()
    for rid in protocol["run_id"]:
        stored = load_run(tmp_path / "out", rid)
        direct = train(**train_kwargs(stored["config"])).summary()
        assert _stable(stored["summary"]) == _stable(direct)


def test_a_policy_episode_keeps_the_default_limit():
    # rollout.policy_episode on a bare model (no limit of its own) stops at the env's default
    # limit (100 moves), as before; it does not become an episode without a limit
    from frozenlab.rollout import policy_episode

    assert len(policy_episode(trap(), np.zeros(2, dtype=np.int64))) == 101
