"""The results store: one Parquet file per finished run, written atomically, read back as pandas.

Layout of a study directory ``DIR``::

    DIR/.lock               fcntl.flock'ed by the one `frozenlab run` working on DIR
    DIR/study.toml          the study file as given
    DIR/study.json          the resolved study (frozenlab.study/1): lakes, environments, cells,
                            seeds (every seed ever run here), run configs and ids, fingerprint
    DIR/runs/<run_id>.parquet

A run file holds the per-episode trace as columns ``episode`` (int32, from 1), ``outcome`` (int8:
0 step limit, 1 goal, 2 hole), ``length`` (int32), ``return`` (float32), ``greedy_length`` (int32,
-1 when the greedy policy after that episode does not reach the goal), ``greedy_success``
(float32, its exact success probability; NaN on deterministic lakes), ``epsilon`` and ``alpha``
(float64, the values the kernel used; for a visit-count α the mean α of the episode's updates).
The schema metadata key ``frozenlab`` holds JSON: the run's resolved ``config``, the
``train_config`` that :func:`frozenlab.train` reported, its ``summary()``, the final ``q`` table
(a nested list: JSON floats read back bit-exactly) and a SHA-256 ``checksum`` over all of these.

A file is written to ``DIR/runs/.<run_id>.<pid>.tmp``, flushed, fsync'ed and renamed into place,
so a run file either exists whole or not at all. A file that cannot be read or whose checksum
does not match is *corrupt*: the runner recomputes it.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import warnings
from pathlib import Path

import numpy as np

from .._files import atomic_write_text
from .config import Study, canonical_json, run_id

__all__ = ["load_results", "load_trace", "load_q", "load_study", "load_run", "run_model",
           "ResultsStore", "StoreError", "CorruptRun", "make_record", "write_record",
           "read_record", "run_path", "COLUMNS", "FORMAT"]

FORMAT = "frozenlab.run/1"
STUDY_FORMAT = "frozenlab.study/1"
META_KEY = b"frozenlab"
RUNS = "runs"
#: Trace columns and their dtypes, in file order.
COLUMNS = (("episode", np.int32), ("outcome", np.int8), ("length", np.int32),
           ("return", np.float32), ("greedy_length", np.int32), ("greedy_success", np.float32),
           ("epsilon", np.float64), ("alpha", np.float64))


#: Encodings that keep a run file small (a 20000-episode run: ~90 kB instead of ~350 kB): the
#: episode counter delta-coded, the smooth float schedules byte-stream-split before zstd.
_ENCODING = {"episode": "DELTA_BINARY_PACKED", "epsilon": "BYTE_STREAM_SPLIT",
             "alpha": "BYTE_STREAM_SPLIT"}
_DICTIONARY = [name for name, _ in COLUMNS if name not in _ENCODING]


class StoreError(ValueError):
    """A study directory that cannot be used (another study's, locked, unwritable, damaged)."""


class CorruptRun(ValueError):
    """A run file that cannot be read or fails its checksum."""


# --------------------------------------------------------------------------- records
def make_record(config: dict, result) -> dict:
    """What the store keeps of one run: its config, ``train()``'s config and summary, the Q
    table and the trace columns (plain arrays and JSON-ready values, so it pickles small)."""
    n = result.episodes
    gs = (result.greedy_success if result.greedy_success is not None
          else np.full(n, np.nan, dtype=np.float32))
    columns = {
        "episode": np.arange(1, n + 1, dtype=np.int32),
        "outcome": result.outcomes, "length": result.lengths, "return": result.returns,
        "greedy_length": result.greedy_lengths, "greedy_success": gs,
        "epsilon": result.epsilons, "alpha": result.alphas,
    }
    columns = {name: np.ascontiguousarray(columns[name], dtype=dtype) for name, dtype in COLUMNS}
    return {"run_id": run_id(config), "config": config, "train_config": result.config,
            "summary": result.summary(), "q": np.ascontiguousarray(result.q, dtype=np.float64),
            "columns": columns}


def _checksum(record: dict) -> str:
    h = hashlib.sha256()
    for name, dtype in COLUMNS:
        a = record["columns"][name]
        h.update(f"{name}:{np.dtype(dtype).str}:{a.shape[0]};".encode())
        h.update(np.ascontiguousarray(a, dtype=np.dtype(dtype).newbyteorder("<")).tobytes())
    q = record["q"]
    h.update(f"q:{q.shape};".encode())
    h.update(np.ascontiguousarray(q, dtype="<f8").tobytes())
    for key in ("run_id", "config", "train_config", "summary"):
        h.update(f"{key}:".encode() + canonical_json(record[key]).encode() + b";")
    return h.hexdigest()


def run_path(out, rid: str) -> Path:
    return Path(out) / RUNS / f"{rid}.parquet"


def write_record(out, record: dict) -> Path:
    """Write ``record`` to ``out/runs/<run_id>.parquet`` atomically (temp file, fsync, rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    meta = {"format": FORMAT, "run_id": record["run_id"], "config": record["config"],
            "train_config": record["train_config"], "summary": record["summary"],
            "q": record["q"].tolist(), "checksum": _checksum(record)}
    table = pa.table({name: record["columns"][name] for name, _ in COLUMNS})
    runs = Path(out) / RUNS
    path = runs / f"{record['run_id']}.parquet"
    tmp = runs / f".{record['run_id']}.{os.getpid()}.tmp"
    try:
        with open(tmp, "wb") as fh:
            # store_schema=False: the metadata lives once, in the Parquet footer (not again in
            # a serialized Arrow schema), so damage to it cannot hide behind a second copy.
            # use_dictionary takes a bool or a list of column names (pyarrow's documented
            # "bool or list"); pyarrow's signature is unannotated, so pyright infers bool from
            # its default True.
            with pq.ParquetWriter(fh, table.schema, compression="zstd",
                                  use_dictionary=_DICTIONARY,  # pyright: ignore[reportArgumentType]
                                  column_encoding=_ENCODING, store_schema=False) as writer:
                writer.write_table(table)
                writer.add_key_value_metadata({META_KEY: json.dumps(meta, allow_nan=False)})
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    _fsync_dir(runs)
    return path


def _fsync_dir(path: Path) -> None:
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


def _read_meta(path: Path) -> dict:
    import pyarrow.parquet as pq

    try:
        schema = pq.read_schema(path)
        meta = json.loads(schema.metadata[META_KEY])
    except FileNotFoundError:
        raise
    except Exception as exc:  # any damage: truncated footer, bad JSON, missing key
        raise CorruptRun(f"{path.name}: unreadable ({exc.__class__.__name__})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CorruptRun(f"{path.name}: not a frozenlab run file")
    return meta


def read_record(path, verify: bool = True) -> dict:
    """Read a run file back into a record; raise :class:`CorruptRun` if it is damaged."""
    import pyarrow.parquet as pq

    path = Path(path)
    meta = _read_meta(path)
    try:
        table = pq.read_table(path)
        columns = {name: table.column(name).to_numpy() for name, _ in COLUMNS}
        for name, dtype in COLUMNS:
            if columns[name].dtype != dtype:
                raise TypeError(f"column {name} has dtype {columns[name].dtype}")
        q = np.asarray(meta["q"], dtype=np.float64)
        record = {k: meta[k] for k in ("run_id", "config", "train_config", "summary")}
    except Exception as exc:
        raise CorruptRun(f"{path.name}: unreadable ({exc.__class__.__name__})") from None
    record["q"] = q
    record["columns"] = columns
    if verify and _checksum(record) != meta.get("checksum"):
        raise CorruptRun(f"{path.name}: checksum mismatch")
    if record["run_id"] != path.stem or run_id(record["config"]) != path.stem:
        raise CorruptRun(f"{path.name}: holds run {record['run_id']}, not {path.stem}")
    return record


# --------------------------------------------------------------------------- the directory
class ResultsStore:
    """A study directory opened for running: locked, checked against the study, cleaned of
    leftover temporary files. Use as a context manager (the lock is released on exit)."""

    def __init__(self, out, study: Study):
        self.out = Path(out)
        self.study = study
        self._lock_fd: int | None = None

    # checks that change nothing, so a refused directory is left as it was
    def _check_existing(self) -> None:
        out = self.out
        if out.exists() and not out.is_dir():
            raise StoreError(f"output directory {str(out)!r}: exists and is not a directory")
        if not out.exists():
            return
        study_json = out / "study.json"
        if study_json.exists():
            self._check_fingerprint(study_json)
            return
        others = [p.name for p in out.iterdir() if p.name != ".lock"]
        if others:
            raise StoreError(f"output directory {str(out)!r}: not empty and holds no frozenlab "
                             "study (no study.json); choose an empty or new directory")

    def _check_fingerprint(self, study_json: Path) -> dict:
        try:
            old = json.loads(study_json.read_text())
            fingerprint, name = old["fingerprint"], old["name"]
        except (OSError, ValueError, KeyError, TypeError):
            raise StoreError(f"output directory {str(self.out)!r}: study.json is unreadable; "
                             "choose another directory") from None
        if fingerprint != self.study.fingerprint:
            raise StoreError(
                f"output directory {str(self.out)!r} holds results of a different study "
                f"({name!r}, fingerprint {fingerprint}; this study {self.study.name!r} has "
                f"{self.study.fingerprint}); use another --out or remove it")
        return old

    def open(self) -> ResultsStore:
        self._check_existing()
        out = self.out
        try:
            out.mkdir(parents=True, exist_ok=True)
            if not os.access(out, os.W_OK | os.X_OK):
                raise PermissionError(errno.EACCES, "permission denied")
            fd = os.open(out / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise StoreError(f"output directory {str(out)!r}: cannot write there "
                             f"({exc.strerror or exc.__class__.__name__})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise StoreError(f"output directory {str(out)!r} is in use by another frozenlab run "
                             "(its .lock is held); wait for it to finish or use another "
                             "--out") from None
        self._lock_fd = fd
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
            old = self._check_fingerprint(study_json)
            seeds |= set(old.get("seeds", []))
        merged = self.study.with_seeds(seeds)
        try:
            (out / RUNS).mkdir(exist_ok=True)
            atomic_write_text(out / "study.toml", self.study.source_text)
            atomic_write_text(out / "study.json", json.dumps(merged.to_dict(), indent=1) + "\n")
        except OSError as exc:
            raise StoreError(f"output directory {str(out)!r}: cannot write there "
                             f"({exc.strerror or exc.__class__.__name__})") from None
        for tmp in (out / RUNS).glob(".*.tmp"):  # left by a killed run; we hold the lock
            tmp.unlink(missing_ok=True)
        for tmp in out.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)

    def close(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock
            self._lock_fd = None

    def __enter__(self) -> ResultsStore:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def check(self, rid: str) -> str:
        """``"done"`` (a valid file), ``"missing"`` or ``"corrupt"``."""
        path = run_path(self.out, rid)
        if not path.exists():
            return "missing"
        try:
            read_record(path)
        except CorruptRun:
            return "corrupt"
        except FileNotFoundError:
            return "missing"
        return "done"

    def write(self, record: dict) -> Path:
        return write_record(self.out, record)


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
    if not isinstance(data, dict) or data.get("format") != STUDY_FORMAT:
        raise StoreError(f"{str(path)!r}: not a frozenlab study file")
    return data


def _file(out, rid: str) -> Path:
    path = run_path(out, rid)
    if not path.exists():
        raise StoreError(f"run {rid!r}: no finished run in {str(out)!r}")
    return path


def load_run(out, rid: str) -> dict:
    """A run's stored ``config``, ``train_config`` and ``summary`` (no trace), from metadata."""
    meta = _read_meta(_file(out, rid))
    return {k: meta[k] for k in ("run_id", "config", "train_config", "summary")}


def load_trace(out, rid: str, verify: bool = True):
    """A run's per-episode trace as a :class:`pandas.DataFrame` (columns of :data:`COLUMNS`)."""
    import pandas as pd

    record = read_record(_file(out, rid), verify=verify)
    return pd.DataFrame({name: record["columns"][name] for name, _ in COLUMNS})


def load_q(out, rid: str) -> np.ndarray:
    """A run's final Q table, states × actions (float64)."""
    meta = _read_meta(_file(out, rid))
    return np.asarray(meta["q"], dtype=np.float64)


def run_model(out, rid: str):
    """The :class:`~frozenlab.TabularModel` a run trained on, rebuilt from its config."""
    from ..maps import LakeMap
    from ..model import TabularModel, resolve_rewards

    c = load_run(out, rid)["config"]
    rewards = resolve_rewards(c["rewards"])  # a scheme name, or (goal, hole, step) as a list
    return TabularModel.from_lake(LakeMap.parse(c["map"]), rewards=rewards,
                                  actions=c["actions"], slip=c["slip"])


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, out)
    else:
        out[prefix] = tuple(value) if isinstance(value, list) else value


IDENTITY = ("run_id", "lake", "environment", "algorithm", "seed", "episodes")


def load_results(out, verify: bool = False):
    """One row per finished run in the study directory ``out``, as a :class:`pandas.DataFrame`.

    Columns: ``run_id, lake, environment, algorithm, seed, episodes``, then the run's resolved
    settings (``rewards``, ``actions``, ``slip``, ``max_steps``, ``gamma``, ``q_init``,
    ``check_every``, MC's ``first_visit`` / ``learn_truncated``, schedules flattened as
    ``alpha.kind``, ``epsilon.start``, ...), then every key of ``TrainingResult.summary()``.
    Rows follow the study's grid order. Only the files' metadata is read unless ``verify`` (read
    every trace and check its checksum); unreadable files are skipped with a warning.
    """
    import pandas as pd

    study = load_study(out)
    order = {r["run_id"]: i for i, r in enumerate(study.get("runs", []))}
    rows = []
    settings: dict[str, None] = {}
    summaries: dict[str, None] = {}
    runs = Path(out) / RUNS
    files = sorted(runs.glob("*.parquet")) if runs.is_dir() else []
    for path in files:
        try:
            meta = read_record(path) if verify else _read_meta(path)
        except (CorruptRun, FileNotFoundError) as exc:
            warnings.warn(f"skipping run file {path.name}: {exc}", stacklevel=2)
            continue
        config = meta["config"]
        row = {"run_id": meta["run_id"]}
        for key in IDENTITY[1:]:
            row[key] = config[key]
        flat: dict = {}
        for key, value in config.items():
            if key not in IDENTITY and key != "map":
                _flatten(key, value, flat)
        row.update(flat)
        settings.update(dict.fromkeys(flat))
        for key, value in meta["summary"].items():
            row.setdefault(key, value)
        summaries.update(dict.fromkeys(meta["summary"]))
        rows.append(row)
    rows.sort(key=lambda r: (order.get(r["run_id"], len(order)), r["run_id"]))
    columns: list[str] = list(IDENTITY)
    for group in (settings, summaries):  # settings, then the summary; each in first-seen order
        for key in group:
            if key not in columns:
                columns.append(key)
    return pd.DataFrame(rows, columns=columns)
