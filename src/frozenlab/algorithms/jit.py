"""How the kernels are compiled: numba's options for the helpers and the kernels, and the
directory numba caches them in.

numba keys a function's on-disk cache on that function's own source file, but each kernel
inlines helpers from other files of this package and ``schedules.py``, and bakes in the outcome
codes of ``model.py``: after an edit there, numba would load the kernel cached before and run
the old helpers. So the kernels are cached in a directory named after a digest of every source
they compile in (:func:`kernel_sources`): an edit of any of them gives a new directory, where
numba compiles afresh. numba is told the directory through its documented ``NUMBA_CACHE_DIR``,
the one piece of process-wide state this package sets (docs/design.md). A user's own
``NUMBA_CACHE_DIR`` is kept: the kernels' directory is made inside it.

numba reads ``NUMBA_CACHE_DIR`` when it is imported, and a function's cache directory is fixed
when it is decorated with ``cache=True``. So the directory is set here, before this module
imports numba and before any module of the package decorates a function (every one imports its
options from here). Only if numba was imported before (by the user's code) is its configuration
read again, by ``numba.core.config.reload_config()``, which its compiler also calls whenever a
``NUMBA_`` variable has changed.
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from collections.abc import Iterable, MutableMapping
from pathlib import Path

__all__ = ["HELPER", "KERNEL", "CACHE_PREFIX", "CACHE_DIR", "kernel_sources", "sources_digest",
           "cache_dir", "use_cache_dir"]

#: Options of every helper: compiled into the kernel that calls it (numba IR inlining), so the
#: whole step loop is one function that LLVM optimises as a unit.
HELPER = {"cache": True, "inline": "always", "error_model": "numpy"}

#: Options of the kernels. ``_nrt=False`` turns numba's reference counting off inside the
#: kernel: kernels allocate nothing (every array comes from ``train()``, which keeps it alive for
#: the call), yet with the runtime on, each inlined helper call increfs and decrefs its array
#: arguments with atomic instructions, which took about three quarters of the run time.
#: ``error_model="numpy"`` drops the ZeroDivisionError checks (no division here can be by zero).
KERNEL = {"cache": True, "error_model": "numpy", "_nrt": False}

#: The name of a kernel cache directory is this prefix and the digest of the sources.
CACHE_PREFIX = "frozenlab-kernels-"

_PACKAGE = Path(__file__).resolve().parent.parent


def kernel_sources() -> list[Path]:
    """The source files the kernels compile in: every module of this package (kernels, helpers,
    their arguments, options), ``schedules.py`` (the schedules' formula) and ``model.py`` (the
    outcome codes)."""
    here = Path(__file__).resolve().parent
    return sorted(here.glob("*.py")) + [_PACKAGE / "schedules.py", _PACKAGE / "model.py"]


def sources_digest(paths: Iterable[Path]) -> str:
    """16 hex digits of the SHA-256 of the files' names and contents, in the order given."""
    digest = hashlib.sha256()
    for path in paths:
        for part in (path.name.encode(), path.read_bytes()):
            digest.update(len(part).to_bytes(8, "little"))
            digest.update(part)
    return digest.hexdigest()[:16]


def _writable(directory: Path) -> bool:
    """Whether ``directory`` exists or can be made, and takes a file (numba's own test)."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


def cache_dir(digest: str, environ: MutableMapping[str, str]) -> Path | None:
    """The kernels' cache directory for sources of ``digest``: ``CACHE_PREFIX + digest`` inside
    the user's ``NUMBA_CACHE_DIR`` if ``environ`` sets one, else inside this package's
    ``algorithms/__pycache__`` (where numba caches by default), else inside the user's cache
    directory (``$XDG_CACHE_HOME/frozenlab`` or ``~/.cache/frozenlab``, for a read-only
    install); the first where a file can be written. None if none can: numba then falls back to
    its own choice, as without this module.

    A ``NUMBA_CACHE_DIR`` that already names a kernel cache directory was set by this function
    (in this process or in the parent it inherited the variable from): its parent is the base."""
    bases = []
    user = environ.get("NUMBA_CACHE_DIR", "")
    if user:
        base = Path(user)
        bases.append(base.parent if base.name.startswith(CACHE_PREFIX) else base)
    home_cache = environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    bases += [_PACKAGE / "algorithms" / "__pycache__", Path(home_cache) / "frozenlab"]
    for base in bases:
        directory = base / f"{CACHE_PREFIX}{digest}"
        if _writable(directory):
            return directory
    return None


def use_cache_dir(environ: MutableMapping[str, str] = os.environ) -> Path | None:
    """Point numba's ``NUMBA_CACHE_DIR`` at the kernels' cache directory for the current
    sources (see :func:`cache_dir`) and have numba read it; return the directory."""
    directory = cache_dir(sources_digest(kernel_sources()), environ)
    if directory is not None and environ.get("NUMBA_CACHE_DIR") != str(directory):
        environ["NUMBA_CACHE_DIR"] = str(directory)
        if "numba" in sys.modules:  # imported before: it read its configuration then
            import numba.core.config

            numba.core.config.reload_config()
    return directory


#: Where the kernels are cached in this process (None: numba's own choice).
CACHE_DIR = use_cache_dir()
