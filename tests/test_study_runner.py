"""The runner and the results store: every stored run equals ``train()`` called directly (Q,
summary, binned curves and, with full traces, the trace), resume skips finished runs, a study
grows by new cells and seeds computing only the new runs, worker processes give the same bits as
one process, batches, and the CLI commands."""

from __future__ import annotations

import json
import os
import subprocess
import textwrap

import numpy as np
import pytest

import frozenlab
from frozenlab.cli import main
from frozenlab.study import load_curves, load_q, load_run, load_study, load_trace, run_model
from frozenlab.study.config import parse_study, read_study, run_id, train_kwargs
from frozenlab.study.runner import make_batches, run_study
from frozenlab.study.store import (
    COLUMNS,
    CURVE_ARRAYS,
    MAX_BINS,
    STUDY_FORMAT,
    StoreError,
    StoreReader,
    bin_curves,
    bin_width,
    load_arrays,
    read_run_ids,
    run_config,
)
from helpers import assert_same_runs, frozenlab_cmd, one_line_error, snapshot, write_study

STUDY = textwrap.dedent("""
    name = "tiny"
    seeds = 2
    algorithms = ["mc", "sarsa", "q_learning"]
    [[lakes]]
    map = "4x4"
    episodes = 450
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


def _batch_files(out):
    return sorted((out / "runs").glob("batch-*.parquet"))


def _mtimes(out):
    return {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """The tiny study, run once in this process (binned curves, the default)."""
    tmp = tmp_path_factory.mktemp("finished")
    study = read_study(write_study(tmp, STUDY, "tiny.toml"))
    report = run_study(study, tmp / "out", workers=1, notice=_quiet)
    return study, tmp / "out", report


@pytest.fixture(scope="module")
def finished_full(finished, tmp_path_factory):
    """The same study with full traces."""
    study = finished[0]
    out = tmp_path_factory.mktemp("full") / "out"
    report = run_study(study, out, workers=1, notice=_quiet, traces="full")
    return study, out, report


def test_store_layout_and_report(finished):
    study, out, report = finished
    assert report.runs == report.computed == N_RUNS and report.skipped == 0
    assert report.steps > 0 and report.seconds > 0 and report.batches >= 1
    assert report.traces == "binned"
    assert (out / "study.toml").read_text() == STUDY
    stored = json.loads((out / "study.json").read_text())
    assert stored["format"] == STUDY_FORMAT and len(stored["runs"]) == N_RUNS
    assert stored["fingerprint"] == study.fingerprint
    files = _batch_files(out)
    assert sorted(p.name for p in (out / "runs").iterdir()) == [p.name for p in files]
    assert len(files) == report.batches
    held = [rid for p in files for rid in read_run_ids(p)]
    assert sorted(held) == sorted(run_id(r) for r in study.runs)  # each run once
    assert load_study(out) == stored


def _check_run(out, config, full: bool) -> None:
    rid = run_id(config)
    direct = frozenlab.train(**train_kwargs(config))
    assert load_q(out, rid).tobytes() == direct.q.tobytes()
    stored = load_run(out, rid)
    assert stored["config"] == run_config(config)
    assert stored["train_config"] == direct.config
    assert _stable(stored["summary"]) == _stable(direct.summary())
    # the binned curves, recomputed from train()'s own trace: the same bits
    expected = bin_curves(direct)
    curves = load_arrays(out, [rid], [f"curve.{name}" for name, _ in CURVE_ARRAYS])[rid]
    for name, dtype in CURVE_ARRAYS:
        assert curves[f"curve.{name}"].dtype == np.dtype(dtype)
        assert curves[f"curve.{name}"].tobytes() == expected[name].tobytes(), name
    frame = load_curves(out, rid)
    assert frame["episodes"].sum() == config["episodes"]
    assert frame["episode"].iloc[-1] == config["episodes"]
    assert np.allclose(frame["reached"] + frame["fell"] + frame["cut"], 1.0)
    reached = np.add.reduceat(direct.outcomes == 1, np.arange(0, direct.episodes,
                                                              bin_width(direct.episodes)))
    np.testing.assert_array_equal(frame["reached"] * frame["episodes"], reached)
    if not full:
        with pytest.raises(StoreError, match="binned curves only"):
            load_trace(out, rid)
        trace = load_trace(out, rid, recompute=True)  # trained again, checked against its Q
    else:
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


def test_every_stored_run_equals_train_called_directly(finished):
    study, out, _ = finished
    for config in study.runs:
        _check_run(out, config, full=False)


def test_full_traces_store_every_episode(finished, finished_full):
    study, out, report = finished_full
    assert report.traces == "full" and report.computed == N_RUNS
    for config in study.runs:
        _check_run(out, config, full=True)
    binned = sum(p.stat().st_size for p in _batch_files(finished[1]))
    full = sum(p.stat().st_size for p in _batch_files(out))
    assert full > binned


def test_bins():
    assert MAX_BINS == 200
    assert [bin_width(n) for n in (1, 150, 200, 201, 3000, 50000)] == [1, 1, 1, 2, 15, 250]
    result = frozenlab.train("q_learning", "4x4", episodes=403, seed=3)
    curves = bin_curves(result)
    assert curves["episode"].tolist()[-3:] == [399, 402, 403]  # width 3, the last bin of 1
    assert len(curves["episode"]) == 135
    assert curves["reached"].sum() == (result.outcomes == 1).sum()
    assert curves["fell"].sum() == (result.outcomes == 2).sum()
    assert curves["correct"].sum() == (result.greedy_lengths >= 0).sum()


def test_run_model_rebuilds_the_model(finished):
    study, out, _ = finished
    for config in study.runs[::5]:
        model = run_model(out, run_id(config))
        direct = frozenlab.train(**{**train_kwargs(config), "episodes": 1}).model
        for name in ("next_state", "prob", "reward", "outcome", "valid", "start"):
            np.testing.assert_array_equal(getattr(model, name), getattr(direct, name))


def test_load_results_frame(finished, finished_full):
    study, out, _ = finished
    frame = frozenlab.load_results(out)
    assert len(frame) == N_RUNS
    assert list(frame.columns[:7]) == ["run_id", "lake", "environment", "algorithm", "setting",
                                      "seed", "episodes"]
    assert list(frame["run_id"]) == [run_id(r) for r in study.runs]  # grid order
    assert list(frame["setting"]) == [r.get("setting", "default") for r in study.runs]
    for column in ("gamma", "epsilon.kind", "epsilon.episodes", "alpha.kind", "max_steps",
                   "rewards", "actions", "slip", "first_visit"):
        assert column in frame.columns, column
    summary = load_run(out, run_id(study.runs[0]))["summary"]
    assert set(summary) <= set(frame.columns)
    assert set(frame["environment"]) == {"original", "valid", "slippery"}
    assert (frame["epsilon.episodes"] == 225).all()
    assert frame.groupby(["lake", "environment", "algorithm", "setting"]).size().tolist() \
        == [2] * 9
    verified = frozenlab.load_results(out, verify=True)
    assert verified.equals(frame)
    full = frozenlab.load_results(finished_full[1])
    stable = [c for c in frame.columns if c not in TIMING]
    assert full[stable].equals(frame[stable])  # the same runs, whatever is kept of the trace


def test_resume_skips_finished_runs(finished, tmp_path):
    study, out, _ = finished
    mtimes = _mtimes(out)
    report = run_study(study, out, workers=1, notice=_quiet)
    assert report.computed == 0 and report.skipped == N_RUNS and report.steps == 0
    assert _mtimes(out) == mtimes
    # a missing batch file: only its runs are recomputed, into a new file of the same runs
    victim = _batch_files(out)[0]
    ids = read_run_ids(victim)
    qs = {rid: load_q(out, rid) for rid in ids}
    victim.unlink()
    report = run_study(study, out, workers=1, notice=_quiet)
    assert report.computed == len(ids) and report.recomputed == 0
    for rid in ids:
        assert load_q(out, rid).tobytes() == qs[rid].tobytes()
    after = _mtimes(out)
    assert {k: v for k, v in after.items() if k in mtimes} == \
        {k: v for k, v in mtimes.items() if k in after and k != victim.name}


def test_more_seeds_grow_the_same_study(tmp_path):
    """... and a reader held across the growth finds the new runs (its index is built again
    when a run is not in it) and reads what a call without a reader reads."""
    path = write_study(tmp_path, STUDY, "tiny.toml")
    out = tmp_path / "out"
    first = run_study(read_study(path, seeds=1), out, workers=1, notice=_quiet)
    assert first.computed == N_RUNS // 2
    reader = StoreReader()
    old_id = run_id(read_study(path, seeds=1).runs[0])
    assert load_q(out, old_id, reader=reader).tobytes() == load_q(out, old_id).tobytes()
    second = run_study(read_study(path, seeds=2), out, workers=1, notice=_quiet)
    assert second.computed == N_RUNS // 2 and second.skipped == N_RUNS // 2
    new_id = next(rid for c in read_study(path, seeds=2).runs if (rid := run_id(c)) != old_id
                  and c["seed"] == 1)
    assert load_run(out, new_id, reader=reader) == load_run(out, new_id)
    with pytest.raises(StoreError, match="no finished run"):
        load_q(out, "0" * 16, reader=reader)
    again = run_study(read_study(path, seeds=1), out, workers=1, notice=_quiet)
    assert again.computed == 0
    assert load_study(out)["seeds"] == [0, 1]  # every seed ever run here
    assert len(frozenlab.load_results(out)) == N_RUNS


def test_new_cells_grow_the_study_and_a_lost_cell_is_refused(tmp_path, capsys):
    """Adding an environment, an algorithm and a hyperparameter value (a new cell each) computes
    only the new runs; a study without one of the stored cells is refused, changing nothing."""
    out = tmp_path / "out"
    small = STUDY.replace('algorithms = ["mc", "sarsa", "q_learning"]',
                          'algorithms = ["sarsa", "q_learning"]').replace(
        'slippery = { slip = 0.2, rewards = "reshaped" }\n', "").replace(
        '[hyperparameters.mc]\nalpha = "visit_count"\n', "")
    first = run_study(parse_study(small), out, workers=1, notice=_quiet)
    assert first.computed == 2 * 2 * 2
    before = _mtimes(out)
    grown = parse_study(STUDY)
    path = write_study(tmp_path, STUDY, "grown.toml")
    assert main(["run", str(path), "--out", str(out), "--workers", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["runs"] == N_RUNS and result["skipped"] == 8 and result["computed"] == 10
    assert {k: v for k, v in _mtimes(out).items() if k in before} == before  # old files kept
    stored = load_study(out)
    assert len(stored["cells"]) == 9 and len(stored["runs"]) == N_RUNS
    frame = frozenlab.load_results(out)
    assert list(frame["run_id"]) == [run_id(r) for r in grown.runs]
    # a run is reused by id: the grown study's old runs are bit-identical to a fresh run
    ref = tmp_path / "ref"
    run_study(grown, ref, workers=1, notice=_quiet)
    for config in grown.runs:
        rid = run_id(config)
        assert load_q(out, rid).tobytes() == load_q(ref, rid).tobytes()
    # a changed fixed setting: a stored cell is missing from the new study
    changed = write_study(tmp_path, STUDY.replace("gamma = 0.95", "gamma = 0.9"), "changed.toml")
    snap = snapshot(out)
    assert main(["run", str(changed), "--out", str(out), "--workers", "1"]) == 1
    line = one_line_error(capsys.readouterr().err)
    assert "holds results of a different study" in line and "9 of its 9 cells" in line
    assert "with gamma 0.95 where this study has 0.9" in line and "..." not in line, line
    assert snapshot(out) == snap
    # so is a study with fewer cells
    assert main(["run", str(write_study(tmp_path, small, "small.toml")), "--out", str(out),
                 "--workers", "1"]) == 1
    line = one_line_error(capsys.readouterr().err)
    assert "5 of its 9 cells" in line and "algorithm 'mc'" in line  # mc, and sarsa etc. slippery
    assert snapshot(out) == snap


GRID = textwrap.dedent("""
    name = "grid"
    seeds = 2
    algorithms = ["mc", "q_learning"]
    [[lakes]]
    map = "4x4"
    episodes = 300
    [environments]
    original = {}
    [hyperparameters.default]
    gamma = 0.9
    epsilon = ["0.1", { kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }]
    [hyperparameters.mc]
    alpha = ["visit_count", "0.1"]
""")


def test_a_grid_runs_grows_and_keeps_its_run_ids(tmp_path):
    """A grid study: every run equals train() with its own values, load_results has one
    setting per grid point; adding a value to a fixed hyperparameter (gamma 0.9 becomes
    [0.9, 0.99]) relabels the stored settings, keeps their run ids and computes only the new
    runs."""
    out = tmp_path / "out"
    study = parse_study(GRID)
    first = run_study(study, out, workers=2, notice=_quiet)
    assert first.computed == len(study.runs) == (4 + 2) * 2
    for config in study.runs[::3]:
        _check_run(out, config, full=False)
    frame = frozenlab.load_results(out)
    groups = frame.groupby(["lake", "environment", "algorithm", "setting"]).size()
    assert groups.tolist() == [2] * 6
    mc = sorted(frame.loc[frame["algorithm"] == "mc", "setting"].unique())
    assert len(mc) == 4 and all("alpha=" in s and "epsilon=" in s for s in mc)
    assert set(frame["gamma"]) == {0.9}
    grown = parse_study(GRID.replace("gamma = 0.9", "gamma = [0.9, 0.99]"))
    again = run_study(grown, out, workers=1, notice=_quiet)
    assert again.skipped == first.computed and again.computed == first.computed
    frame = frozenlab.load_results(out)
    assert len(frame) == 2 * first.computed and set(frame["gamma"]) == {0.9, 0.99}
    assert all("gamma=" in s for s in frame["setting"])  # the stored runs relabelled
    old = frame[frame["gamma"] == 0.9]
    assert set(old["run_id"]) == {run_id(c) for c in study.runs}  # ids unchanged
    ref = tmp_path / "ref"
    run_study(grown, ref, workers=1, notice=_quiet)
    assert_same_runs(out, ref, [run_id(c) for c in grown.runs])


def test_bytes_per_run(tmp_path):
    """600 binned runs on 4x4 (200 bins each) keep well under 2 kB a run: a 10^5-run sweep is a
    few hundred MB."""
    study = parse_study(textwrap.dedent("""
        name = "size"
        seeds = 300
        algorithms = ["q_learning"]
        [[lakes]]
        map = "4x4"
        episodes = 400
        [environments]
        original = {}
        valid = { actions = "valid" }
    """))
    report = run_study(study, tmp_path / "out", workers=1, notice=_quiet)
    assert report.computed == 600 and report.batches <= 60
    size = sum(p.stat().st_size for p in _batch_files(tmp_path / "out"))
    assert size / report.computed < 2000, size / report.computed


def test_make_batches():
    study = parse_study(STUDY.replace("seeds = 2", "seeds = 200"))
    runs = study.runs  # 1800 runs
    batches = make_batches(runs, 2)
    assert len(batches) <= len(runs) // 10 and [c for b in batches for c in b] == runs
    assert max(map(len, batches)) - min(map(len, batches)) <= 113
    assert [len(b) for b in make_batches(runs[:5], 2)] == [1] * 5
    assert make_batches([], 4) == []
    long = parse_study(STUDY.replace("episodes = 450", "episodes = 3000000"))
    full = make_batches(long.runs, 1, traces="full")  # about 39 MB of trace a run
    assert all(len(b) == 1 for b in full)


@pytest.mark.slow
def test_worker_processes_give_the_same_bits(finished, tmp_path):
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
    assert f"{N_RUNS // 2}/{N_RUNS // 2}" in captured.err and "runs/s" in captured.err


# --------------------------------------------------------------------------- the commands
def test_cli_run_prints_summary_and_json(tmp_path, capsys):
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
    assert result["runs_per_second"] > 0 and result["traces"] == "binned"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out == ""


def test_cli_traces_option(tmp_path, capsys):
    path = write_study(tmp_path, STUDY.replace("seeds = 2", "seeds = 1"), "tiny.toml")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--workers", "1", "--traces", "full",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["traces"] == "full"
    rid = run_id(read_study(path).runs[0])
    assert len(load_trace(out, rid)) == 450
    assert main(["run", str(path), "--out", str(tmp_path / "x"), "--traces", "some"]) == 2
    assert "--traces 'some'" in one_line_error(capsys.readouterr().err)
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_cli_reproduce_runs_the_builtin_study(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["reproduce", "--out", str(out), "--seeds", "1", "--workers", "2",
                 "--no-report", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["runs"] == 18 and result["computed"] == 18 and result["report"] is None
    assert result["traces"] == "full"  # the report draws per-episode figures
    frame = frozenlab.load_results(out)
    assert len(frame) == 18 and set(frame["lake"]) == {"4x4", "10x10"}
    assert load_study(out)["name"] == "report"
    assert len(load_trace(out, frame["run_id"].iloc[0])) == frame["episodes"].iloc[0]


@pytest.mark.slow
def test_python_dash_m_frozenlab(tmp_path):
    path = write_study(tmp_path, STUDY.replace("seeds = 2", "seeds = 1"), "tiny.toml")
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(frozenlab_cmd("run", str(path), "--out", str(tmp_path / "out"),
                                        "--json"), capture_output=True, text=True, env=env,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["computed"] == N_RUNS // 2


@pytest.mark.slow
def test_cli_run_takes_a_builtin_study_by_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no file named "common" here: the name is the built-in study
    out = tmp_path / "common-out"
    assert main(["run", "common", "--out", str(out), "--seeds", "1", "--workers", "2",
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["runs"] == 18 and result["computed"] == 18
    assert load_study(out)["name"] == "common"
    # a file of that name wins over the built-in study
    (tmp_path / "common").write_text("not a study")
    assert main(["run", "common", "--out", str(tmp_path / "other")]) != 0
    assert "common" in capsys.readouterr().err
