"""Atomic file writes, used by every module that writes: a temporary file beside the target,
written, fsync'ed, then renamed over it, so a reader never sees half a file and a crash leaves
nothing but a ``.<name>.*.tmp`` file (which the study store sweeps up on resume). And
:func:`jsonable`, the one conversion of results to what JSON can hold."""

from __future__ import annotations

import contextlib
import math
import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["atomic_write", "atomic_write_bytes", "atomic_write_text", "jsonable"]


def atomic_write(path, write: Callable[[str], object]) -> Path:
    """Call ``write(tmp)`` to fill a temporary file beside ``path``, then move it into place.

    The file gets the mode a plain ``open()`` would give it: that of the file it replaces, or
    0666 less the umask for a new one (the temporary file is created with mode 0666 and the
    kernel applies the umask, as it does for ``open()``).
    """
    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise OSError(f"cannot write {str(target)!r}: directory {str(parent)!r} does not exist")
    tmp = _create_beside(target, parent)
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        with contextlib.suppress(FileNotFoundError):
            os.chmod(tmp, target.stat().st_mode & 0o777)  # a replaced file keeps its mode
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return target


def _create_beside(target: Path, parent: Path) -> str:
    """A new, empty ``.<name>.<random>.tmp`` file in ``parent`` (created exclusively)."""
    for _ in range(100):
        tmp = str(parent / f".{target.name}.{secrets.token_hex(6)}.tmp")
        try:
            os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
            return tmp
        except FileExistsError:
            continue
        except OSError as exc:
            raise OSError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from None
    raise OSError(f"cannot write {str(target)!r}: no free temporary name in {str(parent)!r}")


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` (its directory must exist) through a temporary file."""
    return atomic_write(path, lambda tmp: Path(tmp).write_bytes(data))


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def jsonable(value, rounding: Callable[[float], float | None] | None = None) -> Any:
    """``value`` with what JSON cannot hold made plain: NumPy scalars as Python numbers, tuples
    as lists, keys as strings, non-finite floats as None (JSON has no NaN). ``rounding``, if
    given, is applied to every finite float."""
    if isinstance(value, dict):
        return {str(k): jsonable(v, rounding) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v, rounding) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        if not math.isfinite(value):
            return None
        return value if rounding is None else rounding(value)
    return value
