"""Batch files of both formats: /2 keeps each run's trace as raw bytes (a binary column), /1
(written by earlier versions) as list columns; both read to the same arrays, and the rows'
checksums hold for either."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import frozenlab
from frozenlab.study import store
from frozenlab.study.config import run_id


def _records():
    runs = [("q_learning", "4x4", 0.0, "full"), ("sarsa", "4x4", 1 / 3, "full"),
            ("mc", "4x4", 0.0, "binned")]
    records = []
    for i, (algorithm, lake, slip, traces) in enumerate(runs):
        result = frozenlab.train(algorithm, lake, episodes=40, seed=i, slip=slip,
                                 alpha="visit_count" if algorithm == "mc" else None)
        record = store.make_record({"algorithm": algorithm, "seed": i}, result, traces=traces)
        record["run_id"] = run_id(record["config"])
        records.append((record, result))
    return records


def _as_format_1(path, out):
    """The same batch file as an earlier version wrote it: list columns for the trace."""
    with pq.ParquetFile(path) as pf:
        table = pf.read()
        meta = json.loads(pf.metadata.metadata[store.META_KEY])
    for name, dtype in store.TRACE_ARRAYS:
        column = f"trace.{name}"
        rows = [None if b is None else np.frombuffer(b, dtype=np.dtype(dtype).newbyteorder("<"))
                .tolist() for b in table.column(column).to_pylist()]
        lists = pa.array(rows, pa.large_list(pa.from_numpy_dtype(np.dtype(dtype))))
        index = table.column_names.index(column)
        table = table.set_column(index, column, lists)
    meta["format"] = "frozenlab.batch/1"
    target = out / "runs" / path.name
    with pq.ParquetWriter(target, table.schema, compression="zstd", store_schema=False) as w:
        w.write_table(table)
        w.add_key_value_metadata({store.META_KEY: json.dumps(meta)})
    return target


def test_both_formats_read_to_the_arrays_train_returned(tmp_path):
    records = _records()
    new, old = tmp_path / "new", tmp_path / "old"
    for d in (new, old):
        (d / "runs").mkdir(parents=True)
    path = store.write_batch(new, [r for r, _ in records])
    with pq.ParquetFile(path) as pf:
        assert json.loads(pf.metadata.metadata[store.META_KEY])["format"] == "frozenlab.batch/2"
        assert pa.types.is_binary(pf.schema_arrow.field("trace.outcome").type)
    legacy = _as_format_1(path, old)
    with pq.ParquetFile(legacy) as pf:
        assert pa.types.is_list(pf.schema_arrow.field("trace.outcome").type)
    for batch in (path, legacy):
        read = store.read_batch(batch, verify=True)  # the rows' checksums hold
        for got, (record, result) in zip(read, records, strict=True):
            if record["trace"] is None:
                assert got["trace"] is None
                continue
            np.testing.assert_array_equal(got["trace"]["outcome"], result.outcomes)
            np.testing.assert_array_equal(got["trace"]["length"], result.lengths)
            np.testing.assert_array_equal(got["trace"]["return"],
                                          np.asarray(result.returns, dtype=np.float32))
            np.testing.assert_array_equal(got["trace"]["greedy_length"], result.greedy_lengths)
            if result.greedy_success is None:
                assert got["trace"]["greedy_success"] is None
            else:
                np.testing.assert_array_equal(got["trace"]["greedy_success"],
                                              np.asarray(result.greedy_success, np.float32))
            assert got["trace"]["outcome"].dtype == np.int8
    ids = [r["run_id"] for r, _ in records]
    columns = [f"trace.{name}" for name, _ in store.TRACE_ARRAYS] + ["q"]
    a = store.load_arrays(new, ids, columns)
    b = store.load_arrays(old, ids, columns)
    for rid in ids:
        for c in columns:
            x, y = a[rid][c], b[rid][c]
            assert (x is None) == (y is None), (rid, c)
            if x is not None:
                assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), (rid, c)


def test_a_file_of_an_unknown_format_is_damaged(tmp_path):
    import pytest

    (tmp_path / "runs").mkdir()
    path = store.write_batch(tmp_path, [_records()[0][0]])
    with pq.ParquetFile(path) as pf:
        table = pf.read()
    with pq.ParquetWriter(path, table.schema, store_schema=False) as w:
        w.write_table(table)
        w.add_key_value_metadata({store.META_KEY: json.dumps({"format": "frozenlab.batch/9"})})
    with pytest.raises(store.CorruptRun):
        store.read_batch(path)
