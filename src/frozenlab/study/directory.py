"""A study directory opened for running (:class:`ResultsStore`: the lock, ``study.json``, the
sweep of a killed run's temporary files, the scan for finished and damaged batch files), and
:func:`load_study`, its ``study.json`` read back. The layout is described in
:mod:`frozenlab.study.store`.
"""

from __future__ import annotations

import errno
import json
import os
from collections.abc import Callable
from pathlib import Path

from .._files import atomic_write_text
from .batches import FORMAT, RUNS, batch_files, fsync_dir, read_batch, read_run_ids, write_batch
from .config import STUDY_FORMAT, TRACES, Study, canonical_json, parse_study
from .ids import setting_label
from .records import CorruptRun, StoreError, run_config

__all__ = ["ResultsStore", "load_study"]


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
        if missing and self._made_by_rule_1(missing):
            raise StoreError(
                f"{where} holds runs made with rule 1 of the defaults, which changed where this "
                f"study file leaves values out ({_describe(missing[0], list(self.study.cells))})"
                "; add `defaults = 1` to the study file to resume it, or use another --out for "
                "today's defaults (docs/defaults.md)")
        if missing:
            raise StoreError(
                f"{where} holds results of a different study ({name!r}: {len(missing)} of its "
                f"{len(cells)} cells are not in this study, e.g. "
                f"{_describe(missing[0], list(self.study.cells))}); a "
                "directory grows by new grid values and seeds only; use another --out or "
                "remove it")
        return old

    def _made_by_rule_1(self, missing: list[dict]) -> bool:
        """Whether the stored cells this study lacks are its own under rule 1 of the defaults:
        a file written before rule 2 that leaves values out, run into its old directory."""
        study = self.study
        if study.defaults == 1 or not study.source_text:
            return False
        base = Path(study.source_path).parent if study.source_path else Path(".")
        try:
            before = parse_study(study.source_text, base=base, defaults=1)
        except ValueError:
            return False
        old = {canonical_json(run_config(c)) for c in before.cells}
        return all(canonical_json(run_config(c)) in old for c in missing)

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
        for path in batch_files(self.out):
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
        fsync_dir(self.out / RUNS)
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


def _describe(cell: dict, cells: list[dict]) -> str:
    """A stored ``cell`` that ``cells`` (this study's) lack, in words: its lake, environment and
    algorithm, and the keys in which it differs from the nearest cell of this study with the
    same three (at most three keys, each value as a setting label shows it)."""
    keys = ("lake", "environment", "algorithm")
    head = ", ".join(f"{k} {cell.get(k)!r}" for k in keys)
    alike = [c for c in cells if all(c.get(k) == cell.get(k) for k in keys)]
    if not alike:
        return f"{head}, which this study does not have"

    def differ(other: dict) -> list[str]:
        return sorted(k for k in set(cell) | set(other)
                      if k not in keys + ("map", "setting") and cell.get(k) != other.get(k))

    def short(value) -> str:  # a schedule as its label (linear:1:0.05:20), as a setting shows it
        text = setting_label(value)
        return text if len(text) <= 40 else text[:37] + "..."

    nearest = min(alike, key=lambda c: len(differ(c)))
    named = differ(nearest)
    changes = "; ".join(f"{k} {short(cell.get(k))} where this study has {short(nearest.get(k))}"
                        for k in named[:3])
    more = f" and {len(named) - 3} more" if len(named) > 3 else ""
    return f"{head}, with {changes}{more}"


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
