"""The runner and the results store: every stored run equals ``train()`` called directly, resume
skips finished runs, worker processes give the same bits as one process, and the CLI commands."""

from __future__ import annotations

import json
import os
import subprocess
import textwrap

import numpy as np
import pytest

import frozenlab
from frozenlab.cli import main
from frozenlab.study import load_q, load_run, load_study, load_trace, run_model
from frozenlab.study.config import parse_study, read_study, run_id, train_kwargs
from frozenlab.study.runner import run_study
from frozenlab.study.store import COLUMNS, run_path

STUDY = textwrap.dedent("""
    name = "tiny"
    seeds = 2
    algorithms = ["mc", "sarsa", "q_learning"]
    [[lakes]]
    map = "4x4"
    episodes = 200
    max_steps = 50
    [environments]
    original = { rewards = "original" }
    valid = { actions = "valid" }
    slippery = { slip = 0.2, rewards = "reshaped" }
    [hyperparameters.default]
    gamma = 0.95
    epsilon = { kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }
    [hyperparameters.mc]
    alpha = "visit_count"
""")
N_RUNS = 1 * 3 * 3 * 2
TIMING = ("elapsed_seconds", "steps_per_second")


def _quiet(line):  # notices go nowhere in these tests unless asked for
    pass


def _stable(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING}


@pytest.fixture(scope="module")
def finished(tmp_path_factory, write_study):
    """The tiny study, run once in this process."""
    tmp = tmp_path_factory.mktemp("finished")
    study = read_study(write_study(tmp, STUDY, "tiny.toml"))
    report = run_study(study, tmp / "out", workers=1, notice=_quiet)
    return study, tmp / "out", report


def test_store_layout_and_report(finished):
    study, out, report = finished
    assert report.runs == report.computed == N_RUNS and report.skipped == 0
    assert report.steps > 0 and report.seconds > 0
    assert (out / "study.toml").read_text() == STUDY
    stored = json.loads((out / "study.json").read_text())
    assert stored["fingerprint"] == study.fingerprint and len(stored["runs"]) == N_RUNS
    files = sorted(p.name for p in (out / "runs").iterdir())
    assert files == sorted(f"{run_id(r)}.parquet" for r in study.runs)
    assert load_study(out) == stored


def test_every_stored_run_equals_train_called_directly(finished):
    study, out, _ = finished
    for config in study.runs:
        rid = run_id(config)
        direct = frozenlab.train(**train_kwargs(config))
        trace = load_trace(out, rid)
        assert list(trace.columns) == [name for name, _ in COLUMNS]
        assert [trace[c].dtype for c in trace.columns] == [np.dtype(d) for _, d in COLUMNS]
        np.testing.assert_array_equal(trace["episode"], np.arange(1, config["episodes"] + 1))
        for column, values in (("outcome", direct.outcomes), ("length", direct.lengths),
                               ("return", direct.returns), ("greedy_length", direct.greedy_lengths),
                               ("epsilon", direct.epsilons), ("alpha", direct.alphas)):
            assert trace[column].to_numpy().tobytes() == np.asarray(
                values, dtype=trace[column].dtype).tobytes(), column
        if direct.greedy_success is None:
            assert np.isnan(trace["greedy_success"]).all()
        else:
            assert trace["greedy_success"].to_numpy().tobytes() == direct.greedy_success.tobytes()
        assert load_q(out, rid).tobytes() == direct.q.tobytes()
        stored = load_run(out, rid)
        assert stored["config"] == config
        assert _stable(stored["summary"]) == _stable(direct.summary())


def test_run_model_rebuilds_the_model(finished):
    study, out, _ = finished
    for config in study.runs[::5]:
        model = run_model(out, run_id(config))
        direct = frozenlab.train(**{**train_kwargs(config), "episodes": 1}).model
        for name in ("next_state", "prob", "reward", "outcome", "valid", "start"):
            np.testing.assert_array_equal(getattr(model, name), getattr(direct, name))


def test_load_results_frame(finished):
    study, out, _ = finished
    frame = frozenlab.load_results(out)
    assert len(frame) == N_RUNS
    assert list(frame.columns[:6]) == ["run_id", "lake", "environment", "algorithm", "seed",
                                      "episodes"]
    assert list(frame["run_id"]) == [run_id(r) for r in study.runs]  # grid order
    for column in ("gamma", "epsilon.kind", "epsilon.episodes", "alpha.kind", "max_steps",
                   "rewards", "actions", "slip", "first_visit"):
        assert column in frame.columns, column
    summary = load_run(out, run_id(study.runs[0]))["summary"]
    assert set(summary) <= set(frame.columns)
    assert set(frame["environment"]) == {"original", "valid", "slippery"}
    assert (frame["epsilon.episodes"] == 100).all()
    verified = frozenlab.load_results(out, verify=True)
    assert verified.equals(frame)


def test_resume_skips_finished_runs(finished, tmp_path):
    study, out, _ = finished
    mtimes = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    report = run_study(study, out, workers=1, notice=_quiet)
    assert report.computed == 0 and report.skipped == N_RUNS and report.steps == 0
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()} == mtimes
    # a missing run is the only one recomputed
    victim = run_path(out, run_id(study.runs[3]))
    trace, q = load_trace(out, victim.stem), load_q(out, victim.stem)
    victim.unlink()
    report = run_study(study, out, workers=1, notice=_quiet)
    assert report.computed == 1 and report.recomputed == 0
    assert load_trace(out, victim.stem).equals(trace)
    assert load_q(out, victim.stem).tobytes() == q.tobytes()
    after = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    assert [name for name in after if after[name] != mtimes[name]] == [victim.name]


def test_more_seeds_grow_the_same_study(tmp_path, write_study):
    path = write_study(tmp_path, STUDY, "tiny.toml")
    out = tmp_path / "out"
    first = run_study(read_study(path, seeds=1), out, workers=1, notice=_quiet)
    assert first.computed == N_RUNS // 2
    second = run_study(read_study(path, seeds=2), out, workers=1, notice=_quiet)
    assert second.computed == N_RUNS // 2 and second.skipped == N_RUNS // 2
    again = run_study(read_study(path, seeds=1), out, workers=1, notice=_quiet)
    assert again.computed == 0
    assert load_study(out)["seeds"] == [0, 1]  # every seed ever run here
    assert len(frozenlab.load_results(out)) == N_RUNS


@pytest.mark.slow
def test_worker_processes_give_the_same_bits(finished, tmp_path, assert_same_runs):
    study, ref, _ = finished
    report = run_study(study, tmp_path / "pool", workers=2, notice=_quiet)
    assert report.computed == N_RUNS and report.workers == 2
    assert_same_runs(tmp_path / "pool", ref, [run_id(c) for c in study.runs])


def test_progress_bar_survives_captured_output(tmp_path, capsys):
    study = parse_study(STUDY.replace("seeds = 2", "seeds = 1"))
    report = run_study(study, tmp_path / "out", workers=1, progress=True, notice=_quiet)
    assert report.computed == N_RUNS // 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err


# --------------------------------------------------------------------------- the commands
def test_cli_run_prints_summary_and_json(tmp_path, capsys, write_study):
    path = write_study(tmp_path, STUDY, "tiny.toml")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--workers", "1", "--seeds", "1"]) == 0
    text = capsys.readouterr()
    assert f"{N_RUNS // 2} runs of study 'tiny'" in text.out and "env steps in" in text.out
    assert text.err == ""
    assert main(["run", str(path), "--out", str(out), "--workers", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["runs"] == N_RUNS and result["skipped"] == N_RUNS // 2
    assert result["computed"] == N_RUNS // 2 and result["steps"] > 0
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out == ""


@pytest.mark.slow
def test_cli_reproduce_runs_the_builtin_study(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["reproduce", "--out", str(out), "--seeds", "1", "--workers", "2",
                 "--no-report", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["runs"] == 18 and result["computed"] == 18 and result["report"] is None
    frame = frozenlab.load_results(out)
    assert len(frame) == 18 and set(frame["lake"]) == {"4x4", "10x10"}
    assert load_study(out)["name"] == "report"


@pytest.mark.slow
def test_python_dash_m_frozenlab(tmp_path, write_study, frozenlab_cmd):
    path = write_study(tmp_path, STUDY.replace("seeds = 2", "seeds = 1"), "tiny.toml")
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(frozenlab_cmd("run", str(path), "--out", str(tmp_path / "out"),
                                        "--json"), capture_output=True, text=True, env=env,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["computed"] == N_RUNS // 2
