"""Argument checks shared by the library, the study files and the command line: each raises a
one-line ``ValueError`` that names the input and what was expected."""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["check_int", "check_unit", "check_finite", "show"]


def show(value) -> str:
    """A value as an error line quotes it, at most 60 characters (a table or list as JSON)."""
    text = repr(value) if not isinstance(value, dict | list) else json.dumps(value, default=str)
    return text if len(text) <= 60 else text[:57] + "..."


def check_int(name: str, value, low: int) -> int:
    """``value`` as an int, refusing bools, non-integers and values below ``low``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ValueError(f"{name}: expected an integer >= {low}, got {value!r}")
    return int(value)


def check_unit(name: str, value) -> float:
    """``value`` as a float in [0, 1], refusing bools, NaN and anything else."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating) or not (
        math.isfinite(value) and 0.0 <= value <= 1.0
    ):
        raise ValueError(f"{name}: expected a number in [0, 1], got {value!r}")
    return float(value)


def check_finite(name: str, value) -> float:
    """``value`` as a finite float, refusing bools."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating) or not (
        math.isfinite(value)
    ):
        raise ValueError(f"{name}: expected a finite number, got {value!r}")
    return float(value)
