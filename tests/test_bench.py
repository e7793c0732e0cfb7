"""Smoke test of the benchmark (not a timing test: no speed is asserted)."""

from __future__ import annotations

import io
import json

import pytest

from frozenlab.algorithms import ALGORITHMS
from frozenlab.bench import run_benchmark


def test_run_benchmark_small():
    buf = io.StringIO()
    r = run_benchmark(episodes=30, repeats=1, baseline_steps=50, output=buf)
    assert set(r["maps"]) == {"10x10", "4x4", "8x8 slip 0.2"}
    assert (r["maps"]["8x8 slip 0.2"]["map"], r["maps"]["8x8 slip 0.2"]["slip"]) == ("8x8", 0.2)
    assert r["maps"]["4x4"]["slip"] == 0.0
    for entry in r["maps"].values():
        assert entry["baseline"]["steps_per_second"] > 0
        low, high = entry["baseline"]["steps_per_second_range"]
        assert low == high == entry["baseline"]["steps_per_second"]  # one repeat
        assert entry["baseline"]["steps"] >= 50
        assert set(entry["learners"]) == set(ALGORITHMS)
        for row in entry["learners"].values():
            for key in ("steps_per_second", "steps_per_second_wall", "ratio"):
                assert isinstance(row[key], float) and row[key] > 0
            assert row["steps"] > 0
    assert "Gymnasium baseline" in buf.getvalue()


def test_run_benchmark_json_and_subset():
    buf = io.StringIO()
    r = run_benchmark(episodes=10, repeats=3, algorithms=["q-learning"], json=True,
                      maps=("4x4",), baseline_steps=20, output=buf)
    assert json.loads(buf.getvalue()) == json.loads(json.dumps(r))
    assert list(r["maps"]["4x4"]["learners"]) == ["q_learning"]
    base = r["maps"]["4x4"]["baseline"]
    low, high = base["steps_per_second_range"]
    assert low <= base["steps_per_second"] <= high  # the median of the three repeats


def test_lakes_are_named_with_their_slip():
    from frozenlab.bench import lake_spec

    assert lake_spec("10x10") == ("10x10", 0.0)
    assert lake_spec("8x8 slip 0.2") == ("8x8", 0.2)
    for bad in ("8x8 slop 0.2", "8x8 slip x", "8x8 slip 1", "8x8 slip", "3x3"):
        with pytest.raises(ValueError, match=r"^(lake '8x8|map '3x3')"):
            lake_spec(bad)


def test_the_slippery_baseline_slides():
    """Gymnasium's lake with success_rate 0.8 is frozenlab's slip 0.2: the same moves with the
    same probabilities (the baseline runs on it)."""
    import gymnasium

    from frozenlab.bench import baseline_steps_per_second
    from frozenlab.maps import LakeMap
    from frozenlab.model import TabularModel

    rows = list(LakeMap.builtin("8x8").rows)
    env = gymnasium.make("FrozenLake-v1", desc=rows, is_slippery=True, success_rate=0.8)
    ours = TabularModel.from_lake("8x8", slip=0.2)
    P = env.unwrapped.P
    for s in (0, 9, 27):
        for a in range(4):
            theirs = {}
            for p, s2, _r, _done in P[s][a]:
                theirs[s2] = theirs.get(s2, 0.0) + p
            mine = {}
            for k in range(ours.max_outcomes):
                if ours.prob[s, a, k] > 0:
                    s2 = int(ours.next_state[s, a, k])
                    mine[s2] = mine.get(s2, 0.0) + float(ours.prob[s, a, k])
            assert mine.keys() == theirs.keys() and all(
                abs(mine[k] - theirs[k]) < 1e-12 for k in mine), (s, a)
    sps, steps = baseline_steps_per_second("8x8", 40, slip=0.2, episodes=100)
    assert sps > 0 and steps >= 40
    env.close()


@pytest.mark.parametrize("kwargs", [{"episodes": 0}, {"repeats": 0}, {"algorithms": ["nope"]},
                                    {"maps": ("3x3",)}, {"maps": ("8x8 slip 2",)}])
def test_run_benchmark_rejects(kwargs):
    with pytest.raises(ValueError):
        run_benchmark(**{"episodes": 5, "repeats": 1, "quiet": True, **kwargs})


def test_cli_bench_json(capsys):
    import frozenlab.cli.bench  # noqa: F401  (registers the command if cli/__init__ does not yet)
    from frozenlab.cli import main

    code = main(["bench", "--episodes", "10", "--repeats", "1", "--baseline-steps", "20",
                 "--algorithm", "sarsa", "--json"])
    assert code == 0
    r = json.loads(capsys.readouterr().out)
    assert r["maps"]["10x10"]["learners"]["sarsa"]["ratio"] > 0
    assert main(["bench", "--repeats", "0"]) != 0
