"""The results store: finished runs in batched Parquet files, written atomically, read as pandas.

Layout of a study directory ``DIR``::

    DIR/.lock               locked (``filelock``) by the one `frozenlab run` working on DIR
    DIR/study.toml          the study file as given (the latest invocation's)
    DIR/study.json          the resolved study (frozenlab.study/2): lakes, environments, cells
                            (every cell ever run here), seeds, run configs and ids, fingerprint
    DIR/runs/batch-<digest>.parquet   one file per batch of runs (a worker task)

A batch file has one row per run:

- ``run_id``; ``config`` (the run's resolved config as canonical JSON, without the study's
  ``setting`` label: exactly what the run id hashes), ``train_config`` (what
  :func:`frozenlab.train` reported) and ``summary`` (``TrainingResult.summary()``), JSON text;
- ``q``: the final Q table, row-major float64 (``q_actions`` columns);
- ``curve.*``: the learning curves in bins of :func:`bin_width` episodes (at most
  :data:`MAX_BINS` bins): ``curve.episode`` the last episode of each bin (int32), counts of the
  bin's episodes that reached the goal (``curve.reached``), fell into a hole (``curve.fell``)
  and after which the greedy policy was correct (``curve.correct``) or optimal
  (``curve.optimal``), as the summary defines them (int32), and the mean length and mean return
  of the bin's episodes (float32). :func:`load_curves` turns them into shares;
- ``trace.*`` (only with ``traces = "full"``; null otherwise): the per-episode trace as
  ``train()`` returned it: ``outcome`` (int8), ``length`` (int32), ``return`` (float32),
  ``greedy_length`` (int32), ``greedy_success`` (float32, stochastic lakes) and ``alpha_mean``
  (float32, visit-count α), each the array's little-endian bytes (files of format
  ``frozenlab.batch/1``, which are still read, kept them as list columns). ε and α are
  recomputed from the config's schedules by the kernels' own schedule function, as
  :class:`~frozenlab.TrainingResult` does;
- ``checksum``: a SHA-256 over all of the row's content (ids, JSON, Q, curves, trace).

A file is written to ``DIR/runs/.batch-<digest>.<pid>.tmp``, flushed, fsync'ed and renamed into
place, so it exists whole or not at all; Parquet page checksums are written too. A file that
cannot be read, or a row whose checksum does not match, makes the file *damaged*: the runner
reports it, deletes it (holding the lock) and recomputes its runs. A run is a pure function of
its config, so a run found in any valid file is done, whichever batch computed it.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import warnings
from collections import OrderedDict
from collections.abc import Callable, Generator, Iterable, Mapping
from pathlib import Path

import numpy as np

from .._files import atomic_write_text
from ..metrics import CORRECT_TOLERANCE
from .config import Study, canonical_json, run_id

__all__ = ["load_results", "load_trace", "load_q", "load_curves", "load_arrays", "array_request",
           "load_study", "load_run", "run_model", "recompute_run", "recompute_traces",
           "ResultsStore", "StoreError", "CorruptRun", "make_record", "write_batch", "read_batch",
           "bin_curves", "bin_width", "run_config", "COLUMNS", "CURVE_COLUMNS", "ARRAY_COLUMNS",
           "FORMAT", "STUDY_FORMAT", "TRACES", "MAX_BINS"]

FORMAT = "frozenlab.batch/2"
#: Batch formats this version reads: /1 kept the trace as list columns, /2 keeps each run's
#: trace arrays as raw little-endian bytes (``large_binary``), which read three times faster
#: (a list column decodes a repetition and a definition level per element).
READ_FORMATS = ("frozenlab.batch/1", FORMAT)
STUDY_FORMAT = "frozenlab.study/2"
META_KEY = b"frozenlab"
RUNS = "runs"
TRACES = ("binned", "full")
#: Learning curves keep at most this many bins per run.
MAX_BINS = 200
#: Columns of :func:`load_trace`, and their dtypes, in order.
COLUMNS = (("episode", np.int32), ("outcome", np.int8), ("length", np.int32),
           ("return", np.float32), ("greedy_length", np.int32), ("greedy_success", np.float32),
           ("epsilon", np.float64), ("alpha", np.float64))
#: Per-episode arrays a full trace stores (``None`` where a run has no such column).
TRACE_ARRAYS = (("outcome", np.int8), ("length", np.int32), ("return", np.float32),
                ("greedy_length", np.int32), ("greedy_success", np.float32),
                ("alpha_mean", np.float32))
#: Per-bin arrays of the binned curves.
CURVE_ARRAYS = (("episode", np.int32), ("reached", np.int32), ("fell", np.int32),
                ("correct", np.int32), ("optimal", np.int32), ("length", np.float32),
                ("return", np.float32))
#: Columns of :func:`load_curves`.
CURVE_COLUMNS = ("episode", "episodes", "reached", "fell", "cut", "length", "return", "correct",
                 "optimal")
_JSON = ("config", "train_config", "summary")
#: The stored arrays :func:`load_arrays` reads, and their dtypes: the final Q table, each curve
#: column (``curve.<name>``) and each trace column (``trace.<name>``).
_ARRAY_DTYPES = {"q": np.dtype(np.float64),
                 **{f"curve.{name}": np.dtype(dtype) for name, dtype in CURVE_ARRAYS},
                 **{f"trace.{name}": np.dtype(dtype) for name, dtype in TRACE_ARRAYS}}
ARRAY_COLUMNS = tuple(_ARRAY_DTYPES)


class StoreError(ValueError):
    """A study directory that cannot be used (another study's, locked, unwritable, damaged)."""


class CorruptRun(ValueError):
    """A batch file that cannot be read or fails its checksum."""


# --------------------------------------------------------------------------- records
def run_config(config: dict) -> dict:
    """The part of a run's config that defines it (and that its id hashes): without the study's
    ``setting`` label, which may change when grid axes are added."""
    return {k: v for k, v in config.items() if k != "setting"}


def bin_width(episodes: int) -> int:
    """Episodes per bin of the stored curves: ``ceil(episodes / MAX_BINS)``; bin k holds
    episodes ``k·w + 1 .. min((k + 1)·w, episodes)``."""
    return max(1, -(-int(episodes) // MAX_BINS))


def bin_curves(result, summary: dict | None = None) -> dict[str, np.ndarray]:
    """The binned learning curves of a :class:`~frozenlab.TrainingResult` (see the module
    docstring), from its trace and its summary's optimum and shortest path."""
    summary = result.summary() if summary is None else summary
    n = int(result.episodes)
    w = bin_width(n)
    starts = np.arange(0, n, w)
    ends = np.minimum(starts + w, n)
    counts = (ends - starts).astype(np.float64)
    outcomes = np.asarray(result.outcomes)
    greedy = np.asarray(result.greedy_lengths)
    if result.greedy_success is None:
        correct = greedy >= 0
        shortest = summary.get("shortest_path_length")
        optimal = (greedy == shortest) if shortest is not None else np.zeros(n, dtype=bool)
    else:
        optimum = summary.get("optimal_success_probability")
        optimum = 1.0 if optimum is None else float(optimum)
        success = np.nan_to_num(np.asarray(result.greedy_success, dtype=np.float32), nan=0.0)
        correct = success >= optimum - CORRECT_TOLERANCE
        optimal = success >= optimum - 1e-6

    def count(mask) -> np.ndarray:
        return np.add.reduceat(mask.astype(np.int32), starts).astype(np.int32)

    def mean(values) -> np.ndarray:
        return (np.add.reduceat(np.asarray(values, dtype=np.float64), starts) / counts
                ).astype(np.float32)

    return {"episode": ends.astype(np.int32), "reached": count(outcomes == 1),
            "fell": count(outcomes == 2), "correct": count(correct), "optimal": count(optimal),
            "length": mean(result.lengths), "return": mean(result.returns)}


def make_record(config: dict, result, traces: str = "binned") -> dict:
    """What the store keeps of one run: its config, ``train()``'s config and summary, the final
    Q table, the binned curves and (``traces="full"``) the trace: plain arrays and JSON-ready
    values, so it pickles small."""
    if traces not in TRACES:
        raise ValueError(f"traces: expected one of {', '.join(TRACES)}, got {traces!r}")
    config = run_config(config)
    summary = result.summary()
    trace = _stored_trace(result) if traces == "full" else None
    return {"run_id": run_id(config), "config": config, "train_config": result.config,
            "summary": summary, "q": np.ascontiguousarray(result.q, dtype=np.float64),
            "curves": bin_curves(result, summary), "trace": trace}


def _checksum(record: dict, texts: dict[str, str] | None = None) -> str:
    h = hashlib.sha256()
    h.update(f"run_id:{record['run_id']};".encode())
    for key in _JSON:
        text = texts[key] if texts is not None else canonical_json(record[key])
        h.update(f"{key}:".encode() + text.encode() + b";")
    q = record["q"]
    h.update(f"q:{q.shape};".encode() + np.ascontiguousarray(q, dtype="<f8").tobytes())
    for group, spec in (("curves", CURVE_ARRAYS), ("trace", TRACE_ARRAYS)):
        arrays = record[group]
        if arrays is None:
            h.update(f"{group}:none;".encode())
            continue
        for name, dtype in spec:
            a = arrays[name]
            if a is None:
                h.update(f"{group}.{name}:none;".encode())
                continue
            dt = np.dtype(dtype).newbyteorder("<")
            h.update(f"{group}.{name}:{dt.str}:{a.shape[0]};".encode())
            h.update(np.ascontiguousarray(a, dtype=dt).tobytes())
    return h.hexdigest()


# --------------------------------------------------------------------------- batch files
def batch_name(run_ids: Iterable[str]) -> str:
    digest = hashlib.sha256(",".join(sorted(run_ids)).encode()).hexdigest()[:16]
    return f"batch-{digest}.parquet"


# Arrow arrays are built from their buffers: pa.array() would import pandas (a third of a
# second of every worker's start-up) to check whether its argument is a pandas object.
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
    texts = [{key: canonical_json(r[key]) for key in _JSON} for r in records]
    columns: dict = {"run_id": _strings(pa, [r["run_id"] for r in records])}
    for key in _JSON:
        columns[key] = _strings(pa, [t[key] for t in texts])
    columns["q"] = _list_array(pa, [r["q"].ravel() for r in records], np.float64)
    columns["q_actions"] = _numeric(pa, np.array([r["q"].shape[1] for r in records],
                                                 dtype=np.int32))
    for name, dtype in CURVE_ARRAYS:
        columns[f"curve.{name}"] = _list_array(pa, [r["curves"][name] for r in records], dtype)
    for name, dtype in TRACE_ARRAYS:
        columns[f"trace.{name}"] = _bytes_array(
            pa, [None if r["trace"] is None else r["trace"][name] for r in records], dtype)
    columns["checksum"] = _strings(pa, [_checksum(r, t)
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
    _fsync_dir(runs)
    return path


def _fsync_dir(path: Path) -> None:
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


def _read(path: Path, columns: list[str] | None = None, verify: bool = False):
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
    _meta, table = _read(Path(path), ["run_id"])
    return [str(x) for x in table.column(0).to_pylist()]


def read_batch(path, verify: bool = True, columns: str = "all") -> list[dict]:
    """The records of a batch file; :class:`CorruptRun` if it is damaged.

    ``columns="meta"`` reads only the ids and the JSON (``q``, ``curves`` and ``trace`` are
    absent and nothing is verified)."""
    path = Path(path)
    meta, table = _read(path, ["run_id", "config", "summary"] if columns == "meta" else None,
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
        texts = {key: table.column(key).to_pylist() for key in _JSON}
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
                      **{key: json.loads(texts[key][i]) for key in _JSON},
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
                own = {key: texts[key][i] for key in _JSON}
                if _checksum(record, own) != checksums[i]:
                    raise CorruptRun(f"checksum mismatch (run {ids[i]})")
                if run_id(record["config"]) != ids[i]:
                    raise CorruptRun(f"row {i} holds a run whose config is not its id {ids[i]}")
            records.append(record)
    except CorruptRun:
        raise
    except Exception as exc:
        raise CorruptRun(f"unreadable ({exc.__class__.__name__})") from None
    return records


def _batch_files(out) -> list[Path]:
    runs = Path(out) / RUNS
    if not runs.is_dir():
        return []
    return sorted(p for p in runs.glob("batch-*.parquet") if not p.name.startswith("."))


# --------------------------------------------------------------------------- reading, cached
class _Reader:
    """Which file holds each run, and the decoded files, cached per directory: the index is
    rebuilt when ``runs/`` changes (its mtime: a file added, renamed or removed), a decoded
    file is used while its size and mtime are those it was read with."""

    def __init__(self):
        self._index: dict[str, tuple[tuple, dict[str, Path]]] = {}
        self._files: OrderedDict[tuple, dict[str, dict]] = OrderedDict()

    def _runs_index(self, out, fresh: bool) -> dict[str, Path]:
        key = str(Path(out).resolve())
        try:
            st = (Path(out) / RUNS).stat()
            sig: tuple = (st.st_mtime_ns, st.st_ino)
        except OSError:
            sig = ()
        cached = self._index.get(key)
        if fresh or cached is None or cached[0] != sig:
            index: dict[str, Path] = {}
            for path in _batch_files(out):
                try:
                    for r in read_run_ids(path):
                        index.setdefault(r, path)
                except (CorruptRun, FileNotFoundError):
                    continue
            self._index[key] = cached = (sig, index)
        return cached[1]

    def where(self, out, rid: str) -> Path:
        for fresh in (False, True):  # a miss rebuilds the index once (mtime granularity)
            path = self._runs_index(out, fresh).get(rid)
            if path is not None and path.exists():
                return path
        raise StoreError(f"run {rid!r}: no finished run in {str(out)!r}")

    def locate(self, out, rids: list[str]) -> dict[Path, list[str]]:
        """The batch file of each of ``rids``, as {file: its ids, in the order given}; one
        look-up of the index (rebuilt once if an id or a file is missing)."""
        for fresh in (False, True):
            index = self._runs_index(out, fresh)
            groups: dict[Path, list[str]] = {}
            missing = None
            for rid in rids:
                path = index.get(rid)
                if path is None:
                    missing = rid
                    break
                groups.setdefault(path, []).append(rid)
            if missing is None and all(path.exists() for path in groups):
                return groups
        if missing is None:
            missing = next(r for path, ids in groups.items() if not path.exists() for r in ids)
        raise StoreError(f"run {missing!r}: no finished run in {str(out)!r}")

    def record(self, out, rid: str, verify: bool = True) -> dict:
        path = self.where(out, rid)
        st = path.stat()
        key = (str(path.resolve()), st.st_size, st.st_mtime_ns, verify)
        records = self._files.get(key)
        if records is None:
            try:
                records = {r["run_id"]: r for r in read_batch(path, verify=verify)}
            except CorruptRun as exc:
                raise StoreError(f"run {rid!r}: its batch file {path.name} is damaged ({exc}); "
                                 "rerun the study to recompute it") from None
            self._files[key] = records
            # at most 8 decoded files, and (keeping the newest) at most 64 MB of them on disk
            # (full traces decode to a few times that)
            while len(self._files) > 8 or (len(self._files) > 1 and sum(
                    k[1] for k in self._files) > 64 * 2**20):
                self._files.popitem(last=False)
        self._files.move_to_end(key)
        return records[rid]


_READER = _Reader()


# --------------------------------------------------------------------------- the directory
class ResultsStore:
    """A study directory opened for running: checked against the study, locked, cleaned of
    leftover temporary files. Use as a context manager (the lock is released on exit).

    A directory accepts the study it holds grown: the same name, every stored cell still in
    the study (compared without their ``setting`` labels), any new cells and seeds; it refuses
    anything else, before writing anything."""

    def __init__(self, out, study: Study, traces: str = "binned"):
        if traces not in TRACES:
            raise ValueError(f"traces: expected one of {', '.join(TRACES)}, got {traces!r}")
        self.out = Path(out)
        self.study = study
        self.traces = traces
        self._lock = None

    # checks that change nothing, so a refused directory is left as it was
    def _check_existing(self) -> None:
        out = self.out
        if out.exists() and not out.is_dir():
            raise StoreError(f"output directory {str(out)!r}: exists and is not a directory")
        if not out.exists():
            return
        study_json = out / "study.json"
        if study_json.exists():
            self._check_study(study_json)
            return
        others = [p.name for p in out.iterdir() if p.name != ".lock"]
        if others:
            raise StoreError(f"output directory {str(out)!r}: not empty and holds no frozenlab "
                             "study (no study.json); choose an empty or new directory")

    def _check_study(self, study_json: Path) -> dict:
        where = f"output directory {str(self.out)!r}"
        try:
            old = json.loads(study_json.read_text())
            fmt, name, cells = old["format"], old["name"], old["cells"]
            if not isinstance(cells, list):
                raise TypeError
        except (OSError, ValueError, KeyError, TypeError):
            raise StoreError(f"{where}: study.json is unreadable; choose another "
                             "directory") from None
        if fmt != STUDY_FORMAT:
            raise StoreError(f"{where} was written by an older frozenlab (format {fmt!r}, one "
                             "file per run); use another --out")
        if name != self.study.name:
            raise StoreError(f"{where} holds results of a different study ({name!r}; this study "
                             f"is {self.study.name!r}); use another --out or remove it")
        new = {canonical_json(run_config(c)) for c in self.study.cells}
        missing = [c for c in cells if canonical_json(run_config(c)) not in new]
        if missing:
            raise StoreError(
                f"{where} holds results of a different study ({name!r}: {len(missing)} of its "
                f"{len(cells)} cells are not in this study, e.g. {_describe(missing[0])}); a "
                "directory grows by new grid values and seeds only; use another --out or "
                "remove it")
        return old

    def open(self) -> ResultsStore:
        from filelock import FileLock, Timeout

        self._check_existing()
        out = self.out
        try:
            out.mkdir(parents=True, exist_ok=True)
            if not os.access(out, os.W_OK | os.X_OK):
                raise PermissionError(errno.EACCES, "permission denied")
            lock = FileLock(str(out / ".lock"), timeout=0)
            lock.acquire()
        except Timeout:
            raise StoreError(f"output directory {str(out)!r} is in use by another frozenlab run "
                             "(its .lock is held); wait for it to finish or use another "
                             "--out") from None
        except OSError as exc:
            raise StoreError(f"output directory {str(out)!r}: cannot write there "
                             f"({exc.strerror or exc.__class__.__name__})") from None
        self._lock = lock
        try:
            self._prepare()
        except BaseException:
            self.close()
            raise
        return self

    def _prepare(self) -> None:
        out = self.out
        seeds = set(self.study.seeds)
        study_json = out / "study.json"
        if study_json.exists():  # re-check under the lock
            old = self._check_study(study_json)
            seeds |= set(old.get("seeds", []))
        data = self.study.with_seeds(seeds).to_dict()
        data["format"] = STUDY_FORMAT
        data["store"] = FORMAT
        data["traces"] = self.traces  # what this invocation keeps (a stored run keeps its own)
        try:
            (out / RUNS).mkdir(exist_ok=True)
            atomic_write_text(out / "study.toml", self.study.source_text)
            atomic_write_text(out / "study.json", _study_json(data))
        except OSError as exc:
            raise StoreError(f"output directory {str(out)!r}: cannot write there "
                             f"({exc.strerror or exc.__class__.__name__})") from None
        for tmp in (out / RUNS).glob(".*.tmp"):  # left by a killed run; we hold the lock
            tmp.unlink(missing_ok=True)
        for tmp in out.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)

    def close(self) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def __enter__(self) -> ResultsStore:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def scan(self, notice: Callable[[str], None]) -> tuple[set[str], set[str]]:
        """The ids of the runs finished here (in a batch file that passes its checksums), and
        those of damaged files. Each damaged file is reported through ``notice`` and deleted
        (its runs are then missing, so they are recomputed)."""
        done: set[str] = set()
        damaged: set[str] = set()
        for path in _batch_files(self.out):
            try:
                records = read_batch(path, verify=True)
            except FileNotFoundError:
                continue
            except CorruptRun as exc:
                try:
                    ids = read_run_ids(path)
                except (CorruptRun, FileNotFoundError):
                    ids = []
                damaged.update(ids)
                what = (f"{len(ids)} run{'s' if len(ids) != 1 else ''} of" if ids
                        else "the runs of")
                notice(f"recomputing {what} {RUNS}/{path.name}: file was damaged ({exc})")
                path.unlink(missing_ok=True)
                continue
            done.update(r["run_id"] for r in records)
        _fsync_dir(self.out / RUNS)
        return done, damaged - done

    def write(self, records: list[dict]) -> Path:
        return write_batch(self.out, records)


def _study_json(data: dict) -> str:
    """``study.json``'s text: one top-level key a line and one item a line in its lists (cells,
    runs), each item written by the C encoder (``indent`` would use the pure-Python one, about
    0.2 ms a run)."""
    lines = []
    for key, value in data.items():
        head = f" {json.dumps(key)}: "
        if isinstance(value, list) and value and isinstance(value[0], dict):
            items = ",\n  ".join(json.dumps(v, allow_nan=False) for v in value)
            lines.append(f"{head}[\n  {items}\n ]")
        else:
            lines.append(head + json.dumps(value, allow_nan=False))
    return "{\n" + ",\n".join(lines) + "\n}\n"


def _describe(cell: dict) -> str:
    keys = ("lake", "environment", "algorithm")
    head = ", ".join(f"{k} {cell.get(k)!r}" for k in keys)
    rest = {k: v for k, v in cell.items() if k not in keys + ("map", "setting")}
    text = canonical_json(rest)
    return f"{head} with {text if len(text) <= 120 else text[:117] + '...'}"


# --------------------------------------------------------------------------- reading results
def load_study(out) -> dict:
    """The resolved study stored in ``out/study.json`` (see :meth:`Study.to_dict`)."""
    path = Path(out) / "study.json"
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise StoreError(f"{str(out)!r}: not a frozenlab study directory (no study.json)") from None
    except (OSError, ValueError) as exc:
        raise StoreError(f"{str(path)!r}: unreadable ({exc.__class__.__name__})") from None
    if not isinstance(data, dict) or not str(data.get("format", "")).startswith(
            "frozenlab.study/"):
        raise StoreError(f"{str(path)!r}: not a frozenlab study file")
    if data["format"] != STUDY_FORMAT:
        raise StoreError(f"{str(out)!r} was written by an older frozenlab (format "
                         f"{data['format']!r}, one file per run); rerun its study into a new "
                         "directory")
    return data


def load_run(out, rid: str) -> dict:
    """A run's stored ``run_id``, ``config``, ``train_config`` and ``summary``."""
    record = _READER.record(out, rid)
    return {k: record[k] for k in ("run_id", "config", "train_config", "summary")}


def load_q(out, rid: str) -> np.ndarray:
    """A run's final Q table, states × actions (float64)."""
    return np.array(_READER.record(out, rid)["q"], dtype=np.float64)


def load_curves(out, rid: str):
    """A run's learning curves in bins (:func:`bin_width` episodes each), as a
    :class:`pandas.DataFrame` with one row per bin: ``episode`` (the bin's last episode),
    ``episodes`` (how many it holds), the shares of its episodes that ``reached`` the goal,
    ``fell`` into a hole or were ``cut`` by the step limit, the mean ``length`` and ``return``,
    and the shares of its episodes after which the greedy policy was ``correct`` and
    ``optimal`` (the summary's definitions). Kept for every run, whatever ``traces``."""
    return curves_frame(_READER.record(out, rid)["curves"])


def curves_frame(curves: dict):
    import pandas as pd

    end = curves["episode"].astype(np.int32)
    counts = np.diff(np.concatenate([[0], end])).astype(np.int32)
    n = counts.astype(np.float64)
    reached, fell = curves["reached"] / n, curves["fell"] / n
    return pd.DataFrame({
        "episode": end, "episodes": counts, "reached": reached, "fell": fell,
        "cut": (counts - curves["reached"] - curves["fell"]) / n,
        "length": curves["length"].astype(np.float64),
        "return": curves["return"].astype(np.float64),
        "correct": curves["correct"] / n, "optimal": curves["optimal"] / n})


def has_trace(out, rid: str) -> bool:
    """Whether the run's full per-episode trace is stored (``traces = "full"``)."""
    return _READER.record(out, rid)["trace"] is not None


def _read_columns(path: Path, columns: list[str], verify: bool) -> dict[str, dict]:
    """``columns`` (names of :data:`ARRAY_COLUMNS`) of every run in one batch file, as
    {run id: {column: array or None}}; :class:`CorruptRun` if the file is damaged."""
    names = ["run_id", *columns] + (["q_actions"] if "q" in columns else [])
    meta, table = _read(path, names, verify)
    try:
        if table.num_rows != meta.get("runs"):
            raise ValueError("row count")
        ids = [str(x) for x in table.column("run_id").to_pylist()]
        runs: dict[str, dict] = {rid: {} for rid in ids}
        q_actions = table.column("q_actions").to_pylist() if "q" in columns else None
        for name in columns:
            dtype = _ARRAY_DTYPES[name]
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


def array_request(run_ids, columns, extra=None) -> tuple[list[str], list[str],
                                                         dict[str, list[str]]]:
    """The arguments of :func:`load_arrays` checked and normalised: the ids (strings, in
    order, each once), the columns, and the extra columns per id; ``ValueError`` naming an
    unknown column, or an id of ``extra`` that is not in ``run_ids``."""
    def names(what, given) -> list[str]:
        what = [what] if isinstance(what, str) else list(dict.fromkeys(what))
        unknown = [c for c in what if c not in _ARRAY_DTYPES]
        if unknown:
            raise ValueError(f"{given}: unknown column {unknown[0]!r}; expected names of "
                             f"{', '.join(ARRAY_COLUMNS)}")
        return what

    ids = list(dict.fromkeys(str(r) for r in ([run_ids] if isinstance(run_ids, str)
                                              else run_ids)))
    more = {str(rid): names(what, f"extra[{rid!r}]") for rid, what in (extra or {}).items()}
    known = set(ids)
    stray = [rid for rid in more if rid not in known]
    if stray:
        raise ValueError(f"extra: run {stray[0]!r} is not one of run_ids")
    return ids, names(columns, "columns"), more


def load_arrays(out, run_ids: Iterable[str], columns: Iterable[str],
                extra: Mapping[str, Iterable[str]] | None = None,
                verify: bool = True) -> dict[str, dict[str, np.ndarray | None]]:
    """Stored arrays of many runs at once: for each id of ``run_ids`` (in that order), a dict
    from each of ``columns`` (and of ``extra[id]``, more columns for some of the runs, read in
    the same pass) to the run's array, or None where the run has no such column (the
    ``trace.*`` of a run kept as binned curves, ``trace.greedy_success`` on a deterministic
    lake, ``trace.alpha_mean`` without visit-count α).

    ``columns`` are names of :data:`ARRAY_COLUMNS`: ``"q"`` (the final Q table, states ×
    actions, float64, as :func:`load_q`), ``"curve.<name>"`` (the stored counts and means of
    the binned curves, :data:`CURVE_ARRAYS`; :func:`load_curves` makes shares of them) and
    ``"trace.<name>"`` (:data:`TRACE_ARRAYS`: ``outcome``, ``length``, ``return``,
    ``greedy_length``, ``greedy_success``, ``alpha_mean``, the arrays :func:`load_trace`
    puts in its table). Each batch file that holds one of the runs is read once, and only
    these columns, so the arrays of a whole study cost about one read of its files; they are
    read-only views of one buffer per file and column.

    ``verify`` checks the Parquet page checksums of what is read; the rows' SHA-256 checksums
    cover every column, so only a whole read checks them (:func:`load_trace`, :func:`load_q`,
    ``read_batch(path, verify=True)``). An unknown column raises ``ValueError``; an id with no
    finished run, or a damaged file, :class:`StoreError`."""
    ids, columns, more = array_request(run_ids, columns, extra)
    found: dict[str, dict] = {}
    for path, wanted in _READER.locate(out, ids).items():
        read = list(dict.fromkeys([*columns, *(c for rid in wanted for c in more.get(rid, ()))]))
        try:
            runs = _read_columns(path, read, verify)
        except FileNotFoundError:
            raise StoreError(f"run {wanted[0]!r}: its batch file {path.name} disappeared "
                             "while it was read") from None
        except CorruptRun as exc:
            raise StoreError(f"run {wanted[0]!r}: its batch file {path.name} is damaged "
                             f"({exc}); rerun the study to recompute it") from None
        for rid in wanted:
            if rid not in runs:
                raise StoreError(f"run {rid!r}: no finished run in {str(out)!r}")
            keep = dict.fromkeys([*columns, *more.get(rid, ())])
            found[rid] = {c: runs[rid][c] for c in keep}
    return {rid: found[rid] for rid in ids}


def _trace_frame(config: dict, trace: dict):
    import pandas as pd

    from ..schedules import Schedule

    n = int(config["episodes"])
    eps = Schedule.coerce(dict(config["epsilon"]), "epsilon").values(n)
    if trace["alpha_mean"] is not None:
        alpha = trace["alpha_mean"].astype(float)
    else:
        alpha = Schedule.coerce(dict(config["alpha"]), "alpha").values(n)
    gs = (trace["greedy_success"] if trace["greedy_success"] is not None
          else np.full(n, np.nan, dtype=np.float32))
    columns = {"episode": np.arange(1, n + 1, dtype=np.int32), "outcome": trace["outcome"],
               "length": trace["length"], "return": trace["return"],
               "greedy_length": trace["greedy_length"], "greedy_success": gs,
               "epsilon": eps, "alpha": alpha}
    return pd.DataFrame({name: np.ascontiguousarray(columns[name], dtype=dtype)
                         for name, dtype in COLUMNS})


def load_trace(out, rid: str, verify: bool = True, recompute: bool = False):
    """A run's per-episode trace as a :class:`pandas.DataFrame` (columns of :data:`COLUMNS`).

    Stored only for studies run with ``traces = "full"``; for a run kept as binned curves,
    ``recompute=True`` trains it again from its stored config (a run is a pure function of its
    config) and checks the final Q table against the stored one (:func:`recompute_run`): the
    table a full store would give (its arrays kept in the stored dtypes), else a
    :class:`StoreError` says so."""
    record = _READER.record(out, rid, verify=verify)
    if record["trace"] is not None:
        return _trace_frame(record["config"], record["trace"])
    if not recompute:
        raise StoreError(f"run {rid!r}: {str(out)!r} keeps its binned curves only (the study "
                         "ran with traces = \"binned\"); use load_curves, load_trace(..., "
                         "recompute=True), or rerun the study with traces = \"full\" into a new "
                         "directory")
    return _trace_frame(record["config"], _stored_trace(recompute_run(out, rid)))


def _stored_trace(result) -> dict:
    """A :class:`~frozenlab.TrainingResult`'s per-episode arrays as a full store keeps them:
    the names and dtypes of :data:`TRACE_ARRAYS` (None where the run has no such array)."""
    arrays = {"outcome": result.outcomes, "length": result.lengths, "return": result.returns,
              "greedy_length": result.greedy_lengths, "greedy_success": result.greedy_success,
              "alpha_mean": result.alpha_means}
    return {name: None if arrays[name] is None else np.ascontiguousarray(arrays[name], dtype=dtype)
            for name, dtype in TRACE_ARRAYS}


def _check_recomputed(rid: str, record: dict, result) -> None:
    if result.q.tobytes() != np.ascontiguousarray(record["q"], dtype=np.float64).tobytes():
        raise StoreError(f"run {rid!r}: recomputed from its config, its Q table differs from "
                         "the stored one (a different frozenlab or numpy?)")


def recompute_run(out, rid: str):
    """Train a stored run again from its config and return the
    :class:`~frozenlab.TrainingResult`; :class:`StoreError` if its Q table differs from the
    stored one (another frozenlab, numpy or machine gave other bits)."""
    from .runner import compute_result

    record = _READER.record(out, rid)
    result = compute_result(record["config"])
    _check_recomputed(rid, record, result)
    return result


def recompute_traces(out, run_ids: Iterable[str], workers: int = 1,
                     ) -> Generator[tuple[str, dict[str, np.ndarray | None]], None, None]:
    """:func:`recompute_run` of many runs, on ``workers`` processes
    (:func:`frozenlab.study.runner.compute_results`): yields ``(run id, arrays)`` in the order
    of ``run_ids``, the arrays of each run's trace as a full store keeps them (the
    ``trace.<name>`` arrays of :func:`load_arrays`, named without the prefix, in the dtypes of
    :data:`TRACE_ARRAYS`). Each Q table is checked against the stored one
    (:class:`StoreError`); closing the iterator early stops the workers."""
    from .runner import compute_results

    ids = [str(rid) for rid in run_ids]
    records = [_READER.record(out, rid) for rid in ids]
    results = compute_results([record["config"] for record in records], workers)
    try:
        for rid, record, result in zip(ids, records, results, strict=True):
            _check_recomputed(rid, record, result)
            yield rid, _stored_trace(result)
    finally:
        results.close()


def _stored_config(out, rid: str) -> dict:
    """A run's stored config, read from its batch file's ``run_id`` and ``config`` columns only
    (Parquet page checksums checked), so a model costs no decoding of the file's arrays."""
    path = _READER.where(out, rid)
    try:
        _meta, table = _read(path, ["run_id", "config"], verify=True)
        ids = table.column("run_id").to_pylist()
        text = table.column("config")[ids.index(rid)].as_py()
        return json.loads(text)
    except (CorruptRun, FileNotFoundError, ValueError, OSError) as exc:
        raise StoreError(f"run {rid!r}: its batch file {path.name} is damaged or gone "
                         f"({exc.__class__.__name__}); rerun the study to recompute it") from None


def run_model(out, rid: str):
    """The :class:`~frozenlab.TabularModel` a run trained on, rebuilt from its config."""
    from ..maps import LakeMap
    from ..model import TabularModel, resolve_rewards

    c = _stored_config(out, rid)
    rewards = resolve_rewards(c["rewards"])  # a scheme name, or (goal, hole, step) as a list
    return TabularModel.from_lake(LakeMap.parse(c["map"]), rewards=rewards,
                                  actions=c["actions"], slip=c["slip"])


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, out)
    else:
        out[prefix] = tuple(value) if isinstance(value, list) else value


IDENTITY = ("run_id", "lake", "environment", "algorithm", "setting", "seed", "episodes")


def load_results(out, verify: bool = False):
    """One row per finished run in the study directory ``out``, as a :class:`pandas.DataFrame`.

    Columns: ``run_id, lake, environment, algorithm, setting, seed, episodes``, then the run's
    resolved settings (``rewards``, ``actions``, ``slip``, ``max_steps``, ``gamma``, ``q_init``,
    ``check_every``, MC's ``first_visit`` / ``learn_truncated``, schedules flattened as
    ``alpha.kind``, ``epsilon.start``, ...), then every key of ``TrainingResult.summary()``.
    ``setting`` is the id of the run's grid point (``"default"`` without grids), so
    ``df.groupby(["lake", "environment", "algorithm", "setting"])`` groups the seeds of each.
    Rows follow the study's grid order. Only ids, configs and summaries are read unless
    ``verify`` (read everything and check the checksums); damaged files are skipped with a
    warning.
    """
    import pandas as pd

    study = load_study(out)
    order: dict[str, int] = {}
    labels: dict[str, str] = {}
    for i, r in enumerate(study.get("runs", [])):
        order[r["run_id"]] = i
        labels[r["run_id"]] = r.get("setting", "default")
    rows = []
    seen: set[str] = set()
    settings: dict[str, None] = {}
    summaries: dict[str, None] = {}
    for path in _batch_files(out):
        try:
            records = read_batch(path, verify=verify, columns="all" if verify else "meta")
        except (CorruptRun, FileNotFoundError) as exc:
            warnings.warn(f"skipping batch file {path.name}: {exc}", stacklevel=2)
            continue
        for record in records:
            rid = record["run_id"]
            if rid in seen:
                continue
            seen.add(rid)
            config = record["config"]
            row = {"run_id": rid}
            for key in IDENTITY[1:]:
                row[key] = (labels.get(rid, config.get("setting", "default"))
                            if key == "setting" else config[key])
            flat: dict = {}
            for key, value in config.items():
                if key not in IDENTITY and key != "map":
                    _flatten(key, value, flat)
            row.update(flat)
            settings.update(dict.fromkeys(flat))
            for key, value in record["summary"].items():
                row.setdefault(key, value)
            summaries.update(dict.fromkeys(record["summary"]))
            rows.append(row)
    rows.sort(key=lambda r: (order.get(r["run_id"], len(order)), r["run_id"]))
    columns: list[str] = list(IDENTITY)
    for group in (settings, summaries):  # settings, then the summary; each in first-seen order
        for key in group:
            if key not in columns:
                columns.append(key)
    return pd.DataFrame(rows, columns=columns)
