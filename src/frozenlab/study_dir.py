"""A study directory as its readers (``frozenlab calibrate``, the report) open it: the one check
that the path is a directory, with the message a user can act on, and the results of a finished
study.

The directory's contents (``study.json``, the batch files) are :mod:`frozenlab.study.store`'s;
this module only says, before reading them, what is wrong with the path itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .study.store import load_results, load_study

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["check_study_dir", "load_finished_results"]


def check_study_dir(path) -> Path:
    """``path`` as a :class:`~pathlib.Path` if it is an existing directory, else a
    ``ValueError`` with one line: ``study directory 'PATH' does not exist`` or ``... is not a
    directory``. Whether it holds a study is for the store's reads to say."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"study directory {str(path)!r} does not exist")
    if not path.is_dir():
        raise ValueError(f"study directory {str(path)!r} is not a directory")
    return path


def load_finished_results(directory) -> pd.DataFrame:
    """The results of a finished study directory (every run of its ``study.json`` stored), or a
    ``ValueError`` with one line: missing, not a directory, not a study, unfinished."""
    path = check_study_dir(directory)
    study = load_study(path)
    results = load_results(path)
    expected = {r["run_id"] for r in study.get("runs", [])}
    found = set(results["run_id"]) if len(results) else set()
    if not expected or not found:
        raise ValueError(f"study directory {str(path)!r} holds no finished runs (run "
                         "'frozenlab run STUDY.toml --out DIR' first)")
    if expected - found:
        raise ValueError(f"study directory {str(path)!r} is not finished: "
                         f"{len(expected - found)} of {len(expected)} runs missing (rerun "
                         "'frozenlab run STUDY.toml --out DIR' to finish it)")
    return results
