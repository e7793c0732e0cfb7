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
    assert set(r["maps"]) == {"10x10", "4x4"}
    for entry in r["maps"].values():
        assert entry["baseline"]["steps_per_second"] > 0
        assert entry["baseline"]["steps"] >= 50
        assert set(entry["learners"]) == set(ALGORITHMS)
        for row in entry["learners"].values():
            for key in ("steps_per_second", "steps_per_second_wall", "ratio"):
                assert isinstance(row[key], float) and row[key] > 0
            assert row["steps"] > 0
    assert "Gymnasium baseline" in buf.getvalue()


def test_run_benchmark_json_and_subset():
    buf = io.StringIO()
    r = run_benchmark(episodes=10, repeats=1, algorithms=["q-learning"], json=True,
                      maps=("4x4",), baseline_steps=20, output=buf)
    assert json.loads(buf.getvalue()) == json.loads(json.dumps(r))
    assert list(r["maps"]["4x4"]["learners"]) == ["q_learning"]


@pytest.mark.parametrize("kwargs", [{"episodes": 0}, {"repeats": 0}, {"algorithms": ["nope"]},
                                    {"maps": ("3x3",)}])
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
