"""The store's reader: which batch file holds each run, and the records of the files it read,
kept by whoever reads many runs one at a time (the report's source holds one).

Every ``load_*`` function of :mod:`frozenlab.study.store` takes ``reader=``: without one, it
makes its own for that call, so it reads the directory afresh (one pass over the batch files'
``run_id`` columns to find the run, then the run's file). A reader held across calls reads
each of those once.
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

from .batches import batch_files, read_batch, read_run_ids
from .records import CorruptRun, StoreError

__all__ = ["StoreReader"]


class StoreReader:
    """Reads runs of study directories and keeps what it read for the next read.

    - The index: per directory, which batch file holds each run, built on first use from the
      files' ``run_id`` columns and built again, once, when a run asked for is not in it or its
      file is gone (a file written or a damaged one deleted since).
    - The records of the last files read (at most ``max_files``, and, keeping the newest, at
      most ``max_bytes`` of them on disk: full traces decode to a few times that).

    A reader trusts that a file it read is not rewritten under it: a batch file is written once
    under a name made of its runs' ids, and a run is a pure function of its config.
    """

    def __init__(self, max_files: int = 8, max_bytes: int = 64 * 2**20):
        self.max_files = max_files
        self.max_bytes = max_bytes
        self._index: dict[Path, dict[str, Path]] = {}
        self._files: OrderedDict[tuple[Path, bool], tuple[int, dict[str, dict]]] = OrderedDict()

    def _runs_index(self, out, fresh: bool) -> dict[str, Path]:
        key = Path(out).resolve()
        index = self._index.get(key)
        if fresh or index is None:
            index = {}
            for path in batch_files(out):
                try:
                    for rid in read_run_ids(path):
                        index.setdefault(rid, path)
                except (CorruptRun, FileNotFoundError):
                    continue
            self._index[key] = index
        return index

    def where(self, out, rid: str) -> Path:
        """The batch file that holds run ``rid``; :class:`StoreError` if none does."""
        for fresh in (False, True):
            path = self._runs_index(out, fresh).get(rid)
            if path is not None and path.exists():
                return path
        raise StoreError(f"run {rid!r}: no finished run in {str(out)!r}")

    def locate(self, out, rids: list[str]) -> dict[Path, list[str]]:
        """The batch file of each of ``rids``, as {file: its ids, in the order given}; one
        look-up of the index (built again once if an id or a file is missing)."""
        missing = None
        groups: dict[Path, list[str]] = {}
        for fresh in (False, True):
            index = self._runs_index(out, fresh)
            groups = {}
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
        """Run ``rid``'s stored record (see :mod:`frozenlab.study.records`), its file's rows'
        checksums checked with ``verify``; :class:`StoreError` if there is none or its file is
        damaged."""
        path = self.where(out, rid)
        key = (path.resolve(), verify)
        kept = self._files.get(key)
        if kept is None:
            try:
                size = path.stat().st_size
                records = {r["run_id"]: r for r in read_batch(path, verify=verify)}
            except FileNotFoundError:
                raise StoreError(f"run {rid!r}: its batch file {path.name} disappeared while "
                                 "it was read") from None
            except CorruptRun as exc:
                raise StoreError(f"run {rid!r}: its batch file {path.name} is damaged ({exc}); "
                                 "rerun the study to recompute it") from None
            self._files[key] = kept = (size, records)
            while len(self._files) > self.max_files or (len(self._files) > 1 and sum(
                    size for size, _ in self._files.values()) > self.max_bytes):
                self._files.popitem(last=False)
        self._files.move_to_end(key)
        records = kept[1]
        if rid not in records:  # the index is older than the file
            raise StoreError(f"run {rid!r}: no finished run in {str(out)!r}")
        return records[rid]
