"""Reading the results table's columns the same way in every part of the report: a column of
flags as booleans, missing values, names in the report's order, and a file-name stem made of
names.

The results table is one row per run (``frozenlab.study.store.load_results``, or a
:class:`~frozenlab.report.source.MemorySource`); a flag such as ``found_correct`` is True, False,
or missing (None or NaN) where a run has no value.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd

__all__ = ["flags", "is_missing", "ordered", "file_stem"]


def flags(series) -> np.ndarray:
    """A column of flags as a boolean array: each value's truth, a missing one (None, pandas'
    NA, NaN) False."""
    return np.array([False if is_missing(v) else bool(v) for v in series], dtype=bool)


def is_missing(value) -> bool:
    """Whether one cell of the table holds no value: None, pandas' NA or a float NaN."""
    return value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value))


def ordered(values, known) -> list:
    """``values`` without repeats: the ``known`` ones in their order, then the rest sorted."""
    present = list(dict.fromkeys(str(v) for v in values))
    return [k for k in known if k in present] + sorted(v for v in present if v not in known)


def file_stem(*parts) -> str:
    """A file-name stem from lake, algorithm and environment names, joined with ``_``: each
    run of characters other than letters, digits, ``_``, ``.`` and ``-`` becomes ``-`` (a study
    may name an environment ``slippery[slip=0.1]``: ``slippery-slip-0.1``), and an empty part
    ``x``."""
    return "_".join(re.sub(r"[^A-Za-z0-9_.-]+", "-", str(p)).strip("-") or "x" for p in parts)
