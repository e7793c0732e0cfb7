"""The report's fast paths give what the slow ones gave.

- ``store.load_arrays`` (many runs' stored arrays, one read per batch file) returns, for every
  run of a full-trace and of a binned store, the arrays of the per-run reads (``load_q``,
  ``load_trace``, the checked records of ``read_batch``); ``extra`` columns come only for their
  runs; bad requests and damaged files raise one-line errors.
- The report's ``RunReader`` gives the same Q tables, learning curves and Figure 11 columns through
  ``load_arrays`` as through the per-run reads of a source without it, on both stores; so does
  ``MemorySource.load_arrays``.
- The drawing pool's workers draw the bytes this process draws, and pass a job's error back.
"""

from __future__ import annotations

import shutil
import textwrap

import numpy as np
import pytest

import frozenlab
from frozenlab.report import MemorySource, StoreSource
from frozenlab.report import figures as fig_mod
from frozenlab.report.runs import FIG11_COLUMNS, RUN_COLUMNS, RunReader
from frozenlab.study import read_study, run_study, store
from helpers import write_study

STUDY = textwrap.dedent("""
    name = "speed-paths"
    seeds = 2
    algorithms = ["mc", "q_learning"]
    [[lakes]]
    map = "4x4"
    episodes = 120
    max_steps = 40
    [environments]
    original = { rewards = "original" }
    slippery = { slip = 0.2, rewards = "reshaped" }
    [hyperparameters.default]
    epsilon = { kind = "linear", start = 1.0, end = 0.05, episodes = "50%" }
    [hyperparameters.mc]
    alpha = "visit_count"
""")
TRACE_NAMES = [name for name, _dtype in store.TRACE_ARRAYS]
CURVE_NAMES = [name for name, _dtype in store.CURVE_ARRAYS]


def _quiet(line):
    pass


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    """The study run twice: with full traces and with binned curves only."""
    tmp = tmp_path_factory.mktemp("speed")
    study = read_study(write_study(tmp, STUDY, "study.toml"))
    run_study(study, tmp / "full", workers=1, notice=_quiet, traces="full")
    run_study(study, tmp / "binned", workers=1, notice=_quiet)
    return {"full": tmp / "full", "binned": tmp / "binned"}


def _records(out) -> dict[str, dict]:
    """Every run's record, read whole and checked against its SHA-256 (the slow path)."""
    return {r["run_id"]: r for path in sorted((out / "runs").glob("batch-*.parquet"))
            for r in store.read_batch(path, verify=True)}


def _same(a, b, what):
    assert a is not None and b is not None, what
    assert a.dtype == b.dtype, what
    np.testing.assert_array_equal(a, b, err_msg=what)


@pytest.mark.parametrize("kind", ["full", "binned"])
def test_load_arrays_are_the_stored_arrays(stores, kind):
    out = stores[kind]
    records = _records(out)
    ids = list(store.load_results(out)["run_id"])
    assert len(ids) == len(records) == 8
    got = store.load_arrays(out, ids, store.ARRAY_COLUMNS)
    assert list(got) == ids
    for rid in ids:
        arrays, record = got[rid], records[rid]
        assert set(arrays) == set(store.ARRAY_COLUMNS)
        _same(arrays["q"], store.load_q(out, rid), f"{rid} q")
        assert not arrays["q"].flags.writeable  # a view of the file's column
        for name in CURVE_NAMES:
            _same(arrays[f"curve.{name}"], record["curves"][name], f"{rid} curve.{name}")
        if kind == "binned":
            assert all(arrays[f"trace.{name}"] is None for name in TRACE_NAMES), rid
            continue
        trace = store.load_trace(out, rid)
        for name in ("outcome", "length", "return", "greedy_length"):
            _same(arrays[f"trace.{name}"], trace[name].to_numpy(), f"{rid} trace.{name}")
        for name in ("greedy_success", "alpha_mean"):
            assert (arrays[f"trace.{name}"] is None) == (record["trace"][name] is None), rid
            if record["trace"][name] is not None:
                _same(arrays[f"trace.{name}"], record["trace"][name], f"{rid} trace.{name}")
    # the slippery runs have success probabilities, the others none; MC has its mean α
    frame = store.load_results(out).set_index("run_id")
    if kind == "full":
        for rid in ids:
            slippery = frame.loc[rid, "environment"] == "slippery"
            assert (got[rid]["trace.greedy_success"] is not None) == slippery, rid
            assert (got[rid]["trace.alpha_mean"] is not None) == \
                (frame.loc[rid, "algorithm"] == "mc"), rid


def test_load_arrays_extra_columns_and_order(stores):
    out = stores["full"]
    ids = list(store.load_results(out)["run_id"])
    picked = [ids[5], ids[0], ids[3]]
    got = store.load_arrays(out, picked, ["q"], extra={ids[0]: ["trace.return", "q"]})
    assert list(got) == picked
    assert set(got[ids[5]]) == {"q"} and set(got[ids[3]]) == {"q"}
    assert list(got[ids[0]]) == ["q", "trace.return"]
    _same(got[ids[0]]["trace.return"], store.load_trace(out, ids[0])["return"].to_numpy(),
          "trace.return")
    one = store.load_arrays(out, ids[1], "trace.outcome")  # one id, one column, as strings
    _same(one[ids[1]]["trace.outcome"], store.load_trace(out, ids[1])["outcome"].to_numpy(),
          "outcome")


def test_load_arrays_bad_requests_and_damaged_files(stores, tmp_path):
    out = stores["full"]
    ids = list(store.load_results(out)["run_id"])
    with pytest.raises(ValueError, match=r"^columns: unknown column 'trace\.steps'; expected"):
        store.load_arrays(out, ids, ["q", "trace.steps"])
    with pytest.raises(ValueError, match=r"^extra\['.*'\]: unknown column 'x'"):
        store.load_arrays(out, ids, ["q"], extra={ids[0]: ["x"]})
    with pytest.raises(ValueError, match=r"^extra: run 'nope' is not one of run_ids"):
        store.load_arrays(out, ids[:1], ["q"], extra={"nope": ["q"]})
    with pytest.raises(store.StoreError, match=r"^run 'nope': no finished run in"):
        store.load_arrays(out, [ids[0], "nope"], ["q"])
    # a batch file cut short after a held reader indexed it: the read names it and says it is
    # damaged; a new reader does not find the run at all
    broken = tmp_path / "broken"
    shutil.copytree(out, broken)
    path = sorted((broken / "runs").glob("batch-*.parquet"))[0]
    victim = store.read_run_ids(path)[0]
    reader = store.StoreReader()
    assert set(store.load_arrays(broken, [victim], ["q"], reader=reader)) == {victim}
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(store.StoreError, match=rf"^run '{victim}': its batch file "
                                               rf"{path.name} is damaged"):
        store.load_arrays(broken, [victim], ["q"], reader=reader)
    with pytest.raises(store.StoreError, match=rf"^run '{victim}': its batch file"):
        store.run_model(broken, victim, reader=reader)
    with pytest.raises(store.StoreError, match=rf"^run '{victim}': no finished run in"):
        store.load_arrays(broken, [victim], ["q"])


class _PerRun:
    """A store source without ``load_arrays``: the report reads it run by run."""

    def __init__(self):
        self._store = StoreSource()

    def __getattr__(self, name):
        if name == "load_arrays":
            raise AttributeError(name)
        return getattr(self._store, name)


def _reads(runs: RunReader, results) -> dict:
    rows = results.to_dict("records")
    return {row["run_id"]: (runs.q(row), *runs.curves(row), runs.figure11_trace(row))
            for row in rows}


@pytest.mark.parametrize("kind", ["full", "binned"])
def test_report_reads_through_load_arrays_equal_the_per_run_reads(stores, kind):
    out = stores[kind]
    results = store.load_results(out)
    fast = RunReader(StoreSource(), out, results)
    fast.prefetch(results["run_id"], RUN_COLUMNS,
                  extra={rid: FIG11_COLUMNS for rid in results["run_id"]})
    slow = RunReader(_PerRun(), out, results)
    got, want = _reads(fast, results), _reads(slow, results)
    for rid, (q, reached, correct, fig11) in want.items():
        f_q, f_reached, f_correct, f_fig11 = got[rid]
        _same(f_q, q, f"{rid} q")
        _same(f_reached, reached, f"{rid} reached")
        _same(f_correct, correct, f"{rid} correct")
        assert list(f_fig11) == ["episode", "outcome", "length", "return"]
        for name in fig11:
            _same(f_fig11[name], fig11[name], f"{rid} {name}")
    # the binned store's curves are the bins' shares, episode by episode
    if kind == "binned":
        rid = results["run_id"].iloc[0]
        bins = store.load_curves(out, rid)
        np.testing.assert_array_equal(got[rid][1], np.repeat(bins["reached"], bins["episodes"]))
    else:  # a slippery run's correct curve: success within the tolerance of the optimum
        row = results[results["environment"] == "slippery"].iloc[0]
        trace = store.load_trace(out, row["run_id"])
        optimum = float(row["optimal_success_probability"])
        expected = trace["greedy_success"].fillna(0.0).to_numpy(float) >= optimum - 0.01
        np.testing.assert_array_equal(got[row["run_id"]][2], expected)


def test_memory_source_arrays_are_the_results_arrays():
    source = MemorySource()
    results = [frozenlab.train("q_learning", "4x4", episodes=50, seed=s, slip=0.1)
               for s in (0, 1)]
    ids = [source.add(r, lake="4x4", environment="slippery") for r in results]
    got = source.load_arrays(None, ids, ["q", "trace.outcome", "trace.greedy_success",
                                         "curve.reached"], extra={ids[1]: ["trace.return"]})
    for rid, result in zip(ids, results, strict=True):
        _same(got[rid]["q"], np.asarray(result.q, dtype=np.float64), "q")
        _same(got[rid]["trace.outcome"], result.outcomes.astype(np.int8), "outcome")
        _same(got[rid]["trace.greedy_success"], result.greedy_success.astype(np.float32),
              "greedy_success")
        _same(got[rid]["curve.reached"], store.bin_curves(result)["reached"], "curve.reached")
    assert "trace.return" not in got[ids[0]]
    _same(got[ids[1]]["trace.return"], results[1].returns.astype(np.float32), "return")
    with pytest.raises(ValueError, match=r"^columns: unknown column 'nope'"):
        source.load_arrays(None, ids, ["nope"])
    with pytest.raises(ValueError, match=r"^run_id 'x': no such run"):
        source.load_arrays(None, ["x"], ["q"])


# ---------------------------------------------------------------------------- the drawing pool
def _jobs() -> list[tuple[str, dict]]:
    lake = frozenlab.LakeMap.builtin("4x4")
    rng = np.random.default_rng(1)
    n = 80
    trace = {"episode": np.arange(1, n + 1, dtype=np.int32),
             "outcome": rng.integers(0, 3, n).astype(np.int8),
             "length": rng.integers(1, 20, n).astype(np.int32),
             "return": rng.normal(size=n).astype(np.float32)}
    return [("episodes", {"groups": [("sarsa", "original", np.array([3.0, 5.0]), 2)],
                          "title": "t"}),
            ("gif", {"lake": lake, "states": [0, 1, 2, 6], "cell": 16}),
            ("figure11", {"runs": [{"trace": trace, "title": "a"},
                                   {"trace": trace, "title": "b"}]})]


def test_the_pool_draws_the_bytes_this_process_draws():
    """workers=2 (the package's pool) and workers=1 (this process) give the same bytes; a job's
    error comes back through its future, from either."""
    bad = ("episodes", {"groups": "not groups", "title": "t"})
    with fig_mod.Drawer(workers=1, dpi=40) as here:
        want = [here.submit(kind, args).result() for kind, args in _jobs()]
        with pytest.raises(Exception) as in_process:
            here.submit(*bad).result()
    with fig_mod.Drawer(workers=2, dpi=40) as pool:
        futures = [pool.submit(kind, args) for kind, args in _jobs()]
        got = [future.result(timeout=120) for future in futures]
        with pytest.raises(Exception) as in_worker:
            pool.submit(*bad).result(timeout=120)
    assert got == want
    assert [len(data) for data in got] == [1, 1, 2]
    assert type(in_worker.value) is type(in_process.value)
    for bad_workers in (0, 1.5, True, None):
        with pytest.raises(ValueError, match="^workers: expected an integer >= 1"):
            fig_mod.Drawer(workers=bad_workers)  # type: ignore[arg-type]
