"""Batch files: one Parquet file of several runs' records, written atomically, read back whole,
by columns, or just their run ids (the layout is described in :mod:`frozenlab.study.store`).

A file is written to ``runs/.batch-<digest>.<pid>.tmp``, flushed, fsync'ed and renamed into
place, so it exists whole or not at all; Parquet page checksums are written too. A file that
cannot be read, or a row whose checksum does not match, raises :class:`CorruptRun`.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .config import canonical_json, run_id
from .records import (
    ARRAY_DTYPES,
    CURVE_ARRAYS,
    JSON_FIELDS,
    TRACE_ARRAYS,
    CorruptRun,
    checksum,
)

__all__ = ["write_batch", "read_batch", "read_run_ids", "read_columns", "read_arrow",
           "batch_files", "batch_name", "fsync_dir", "FORMAT", "READ_FORMATS", "META_KEY", "RUNS"]

FORMAT = "frozenlab.batch/2"
#: Batch formats this version reads: /1 kept the trace as list columns, /2 keeps each run's
#: trace arrays as raw little-endian bytes (``large_binary``), which read three times faster
#: (a list column decodes a repetition and a definition level per element).
READ_FORMATS = ("frozenlab.batch/1", FORMAT)
#: The key of a batch file's own metadata in its Parquet footer.
META_KEY = b"frozenlab"
#: The directory of a study directory that holds its batch files.
RUNS = "runs"


def batch_name(run_ids: Iterable[str]) -> str:
    """The file name of the batch of ``run_ids``: a digest of the sorted ids."""
    digest = hashlib.sha256(",".join(sorted(run_ids)).encode()).hexdigest()[:16]
    return f"batch-{digest}.parquet"


# Arrow arrays are built from their buffers: pa.array() would import pandas (a third of a
# second of the runner's start-up) to check whether its argument is a pandas object.
def _numeric(pa, values: np.ndarray):
    values = np.ascontiguousarray(values)
    return pa.Array.from_buffers(pa.from_numpy_dtype(values.dtype), len(values),
                                 [None, pa.py_buffer(values)])


def _strings(pa, texts: list[str]):
    data = [t.encode("utf-8") for t in texts]
    offsets = np.zeros(len(data) + 1, dtype=np.int32)
    np.cumsum([len(d) for d in data], out=offsets[1:])
    return pa.Array.from_buffers(pa.string(), len(data),
                                 [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(data))])


def _list_array(pa, arrays: list, dtype):
    """A large_list<dtype> Arrow column of ``arrays`` (None entries become nulls)."""
    present = [a for a in arrays if a is not None]
    lengths = np.array([0 if a is None else len(a) for a in arrays], dtype=np.int64)
    offsets = np.zeros(len(arrays) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    values = _numeric(pa, np.concatenate(present).astype(dtype, copy=False) if present
                      else np.zeros(0, dtype=dtype))
    validity = None
    if len(present) < len(arrays):
        valid = np.array([a is not None for a in arrays])
        validity = pa.py_buffer(np.packbits(valid, bitorder="little"))
    return pa.Array.from_buffers(pa.large_list(values.type), len(arrays),
                                 [validity, pa.py_buffer(offsets)], children=[values])


def _bytes_array(pa, arrays: list, dtype):
    """A large_binary Arrow column of each array's little-endian bytes as ``dtype`` (None
    entries become nulls); :func:`_lists` reads it back."""
    kind = np.dtype(dtype).newbyteorder("<")
    data = [b"" if a is None else np.ascontiguousarray(a, dtype=kind).tobytes() for a in arrays]
    offsets = np.zeros(len(arrays) + 1, dtype=np.int64)
    np.cumsum([len(d) for d in data], out=offsets[1:])
    validity = None
    if any(a is None for a in arrays):
        valid = np.array([a is not None for a in arrays])
        validity = pa.py_buffer(np.packbits(valid, bitorder="little"))
    return pa.Array.from_buffers(pa.large_binary(), len(arrays),
                                 [validity, pa.py_buffer(offsets), pa.py_buffer(b"".join(data))])


def write_batch(out, records: list[dict]) -> Path:
    """Write ``records`` as one batch file in ``out/runs`` atomically (temp file, fsync, rename)
    and return its path."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not records:
        raise ValueError("write_batch: no records")
    texts = [{key: canonical_json(r[key]) for key in JSON_FIELDS} for r in records]
    columns: dict = {"run_id": _strings(pa, [r["run_id"] for r in records])}
    for key in JSON_FIELDS:
        columns[key] = _strings(pa, [t[key] for t in texts])
    columns["q"] = _list_array(pa, [r["q"].ravel() for r in records], np.float64)
    columns["q_actions"] = _numeric(pa, np.array([r["q"].shape[1] for r in records],
                                                 dtype=np.int32))
    for name, dtype in CURVE_ARRAYS:
        columns[f"curve.{name}"] = _list_array(pa, [r["curves"][name] for r in records], dtype)
    for name, dtype in TRACE_ARRAYS:
        columns[f"trace.{name}"] = _bytes_array(
            pa, [None if r["trace"] is None else r["trace"][name] for r in records], dtype)
    columns["checksum"] = _strings(pa, [checksum(r, t)
                                        for r, t in zip(records, texts, strict=True)])
    table = pa.Table.from_arrays(list(columns.values()), names=list(columns))
    full = sum(r["trace"] is not None for r in records)
    meta = {"format": FORMAT, "runs": len(records), "full_traces": full}
    runs = Path(out) / RUNS
    name = batch_name(r["run_id"] for r in records)
    path = runs / name
    tmp = runs / f".{name[:-len('.parquet')]}.{os.getpid()}.tmp"
    floats = [c for c in table.column_names if c in ("q", "curve.length", "curve.return")]
    try:
        with open(tmp, "wb") as fh:
            # store_schema=False: the metadata lives once, in the Parquet footer. Floats are
            # byte-stream-split (no dictionary), the trace's bytes plain (a dictionary of
            # whole runs' arrays never repeats), the rest dictionary- or RLE-encoded, all zstd.
            with pq.ParquetWriter(
                    fh, table.schema, compression="zstd", store_schema=False,
                    use_dictionary=[c for c in table.column_names  # pyright: ignore[reportArgumentType]
                                    if c not in floats and not c.startswith("trace.")],
                    column_encoding={c: "BYTE_STREAM_SPLIT" for c in floats},
                    write_page_checksum=True) as writer:
                writer.write_table(table)
                writer.add_key_value_metadata({META_KEY: json.dumps(meta)})
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    fsync_dir(runs)
    return path


def fsync_dir(path: Path) -> None:
    """Make a directory's entries (a file renamed into it, one deleted) durable (POSIX)."""
    if os.name != "posix":  # directories cannot be opened (nor need fsync) on Windows
        return
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _lists(column, dtype=None) -> list[np.ndarray | None]:
    """A list<T> Arrow column as one numpy array per row (None for a null); a binary column
    (:func:`_bytes_array`) as the arrays of ``dtype`` its rows' bytes hold."""
    import pyarrow as pa

    arr = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    nulls = arr.is_null().to_numpy(zero_copy_only=False)
    large = pa.types.is_large_binary(arr.type)
    if large or pa.types.is_binary(arr.type):  # binary as Parquet reads it back
        if dtype is None:
            raise TypeError("a binary column needs its dtype")
        kind = np.dtype(dtype).newbyteorder("<")
        _validity, offsets_buffer, data_buffer = arr.buffers()
        offsets = np.frombuffer(offsets_buffer, dtype=np.int64 if large else np.int32)[
            arr.offset:arr.offset + len(arr) + 1]
        data = (np.frombuffer(data_buffer, dtype=np.uint8) if data_buffer is not None
                else np.zeros(0, dtype=np.uint8))
        rows: list[np.ndarray | None] = []
        for i in range(len(arr)):
            if nulls[i]:
                rows.append(None)
                continue
            a = data[offsets[i]:offsets[i + 1]].view(kind)
            rows.append(a if kind.isnative else a.astype(np.dtype(dtype)))
        return rows
    lengths = arr.value_lengths().fill_null(0).to_numpy()
    values = arr.flatten().to_numpy(zero_copy_only=False)
    ends = np.cumsum(lengths)
    out: list[np.ndarray | None] = []
    for i in range(len(arr)):
        out.append(None if nulls[i] else values[ends[i] - lengths[i]:ends[i]])
    return out


def read_arrow(path: Path, columns: list[str] | None = None, verify: bool = False):
    """A batch file's metadata (checked to be a batch file's) and ``columns`` of it (all if
    None) as an Arrow table, from one opening of the file; :class:`CorruptRun` if it is damaged,
    ``FileNotFoundError`` if it is gone. ``verify``: check the Parquet page checksums.

    Read through ``pyarrow.parquet.ParquetFile`` (``read_table`` would import
    ``pyarrow.dataset``, a third of a second, for one file) on one thread (a batch file is a
    single row group, which threads read with more CPU time and little less wall time)."""
    import pyarrow.parquet as pq

    try:
        with pq.ParquetFile(path, page_checksum_verification=verify) as pf:
            meta = json.loads((pf.metadata.metadata or {})[META_KEY])
            if not isinstance(meta, dict) or meta.get("format") not in READ_FORMATS:
                raise CorruptRun("not a frozenlab batch file")
            return meta, pf.read(columns=columns, use_threads=False)
    except (FileNotFoundError, CorruptRun):
        raise
    except Exception as exc:  # any damage: truncated footer, bad JSON, missing key, bad page
        raise CorruptRun(f"unreadable ({exc.__class__.__name__})") from None


def read_run_ids(path) -> list[str]:
    """The run ids a batch file holds (its ``run_id`` column only; no checksum)."""
    _meta, table = read_arrow(Path(path), ["run_id"])
    return [str(x) for x in table.column(0).to_pylist()]


def read_batch(path, verify: bool = True, columns: str = "all") -> list[dict]:
    """The records of a batch file; :class:`CorruptRun` if it is damaged.

    ``columns="meta"`` reads only the ids and the JSON (``q``, ``curves`` and ``trace`` are
    absent and nothing is verified)."""
    path = Path(path)
    meta, table = read_arrow(path, ["run_id", "config", "summary"] if columns == "meta" else None,
                        verify=verify and columns != "meta")
    try:
        if columns == "meta":
            ids = table.column("run_id").to_pylist()
            configs = table.column("config").to_pylist()
            summaries = table.column("summary").to_pylist()
            return [{"run_id": rid, "config": json.loads(c), "summary": json.loads(s)}
                    for rid, c, s in zip(ids, configs, summaries, strict=True)]
        n = table.num_rows
        if n != meta.get("runs"):
            raise ValueError("row count")
        ids = table.column("run_id").to_pylist()
        texts = {key: table.column(key).to_pylist() for key in JSON_FIELDS}
        qs = _lists(table.column("q"))
        q_actions = table.column("q_actions").to_pylist()
        curves = {name: _lists(table.column(f"curve.{name}")) for name, _ in CURVE_ARRAYS}
        traces = {name: _lists(table.column(f"trace.{name}"), dtype)
                  for name, dtype in TRACE_ARRAYS}
        checksums = table.column("checksum").to_pylist()
        records = []
        for i in range(n):
            q = qs[i]
            if q is None or q_actions[i] is None or q.dtype != np.float64:
                raise TypeError("q")
            record = {"run_id": ids[i],
                      **{key: json.loads(texts[key][i]) for key in JSON_FIELDS},
                      "q": q.reshape(-1, int(q_actions[i])),
                      "curves": {name: curves[name][i] for name, _ in CURVE_ARRAYS}}
            has_trace = traces["outcome"][i] is not None
            record["trace"] = ({name: traces[name][i] for name, _ in TRACE_ARRAYS}
                               if has_trace else None)
            for group, spec in (("curves", CURVE_ARRAYS), ("trace", TRACE_ARRAYS)):
                arrays = record[group]
                if arrays is None:
                    continue
                for name, dtype in spec:
                    a = arrays[name]
                    if a is None and (group == "curves" or name in ("outcome", "length",
                                                                     "return", "greedy_length")):
                        raise TypeError(f"{group}.{name} missing")
                    if a is not None and a.dtype != np.dtype(dtype):
                        raise TypeError(f"{group}.{name} has dtype {a.dtype}")
            if verify:
                own = {key: texts[key][i] for key in JSON_FIELDS}
                if checksum(record, own) != checksums[i]:
                    raise CorruptRun(f"checksum mismatch (run {ids[i]})")
                if run_id(record["config"]) != ids[i]:
                    raise CorruptRun(f"row {i} holds a run whose config is not its id {ids[i]}")
            records.append(record)
    except CorruptRun:
        raise
    except Exception as exc:
        raise CorruptRun(f"unreadable ({exc.__class__.__name__})") from None
    return records


def batch_files(out) -> list[Path]:
    """The batch files of the study directory ``out``, sorted by name (none without ``runs/``)."""
    runs = Path(out) / RUNS
    if not runs.is_dir():
        return []
    return sorted(p for p in runs.glob("batch-*.parquet") if not p.name.startswith("."))


def read_columns(path: Path, columns: list[str], verify: bool) -> dict[str, dict]:
    """``columns`` (names of :data:`~frozenlab.study.records.ARRAY_COLUMNS`) of every run in
    one batch file, as {run id: {column: array or None}}; :class:`CorruptRun` if the file is
    damaged."""
    names = ["run_id", *columns] + (["q_actions"] if "q" in columns else [])
    meta, table = read_arrow(path, names, verify)
    try:
        if table.num_rows != meta.get("runs"):
            raise ValueError("row count")
        ids = [str(x) for x in table.column("run_id").to_pylist()]
        runs: dict[str, dict] = {rid: {} for rid in ids}
        q_actions = table.column("q_actions").to_pylist() if "q" in columns else None
        for name in columns:
            dtype = ARRAY_DTYPES[name]
            for i, a in enumerate(_lists(table.column(name), dtype)):
                if a is not None and a.dtype != dtype:
                    raise TypeError(f"{name} has dtype {a.dtype}")
                if name == "q":
                    if a is None or q_actions is None or q_actions[i] is None:
                        raise TypeError("q")
                    a = a.reshape(-1, int(q_actions[i]))
                elif a is None and name.startswith("curve."):
                    raise TypeError(f"{name} missing")
                runs[ids[i]][name] = a
    except FileNotFoundError:
        raise
    except Exception as exc:
        raise CorruptRun(f"unreadable ({exc.__class__.__name__})") from None
    return runs
