"""The learners, one compiled kernel each, and their registry."""

from __future__ import annotations

ALGORITHMS = ("mc", "sarsa", "q_learning", "expected_sarsa", "double_q")
ALIASES = {
    "monte_carlo": "mc", "monte-carlo": "mc", "q-learning": "q_learning", "qlearning": "q_learning",
    "expected-sarsa": "expected_sarsa", "double-q": "double_q", "double_q_learning": "double_q",
}
LABELS = {"mc": "Monte Carlo", "sarsa": "SARSA", "q_learning": "Q-learning",
          "expected_sarsa": "Expected SARSA", "double_q": "Double Q-learning"}


def canonical(name: str) -> str:
    """The canonical algorithm name, accepting the command line's spellings."""
    if not isinstance(name, str):
        raise ValueError(f"algorithm: expected one of {', '.join(ALGORITHMS)}, got {name!r}")
    key = name.strip().lower()
    key = ALIASES.get(key, key)
    if key not in ALGORITHMS:
        raise ValueError(f"algorithm: unknown {name!r}, expected one of "
                         f"{', '.join(ALGORITHMS)} (or q-learning, expected-sarsa, double-q)")
    return key


def _clear_stale_kernel_cache() -> None:
    """numba keys each kernel's on-disk cache on the kernel's own source file only, but the
    kernels inline the helpers of ``_core.py`` and ``../schedules.py``, read the argument types of
    ``_call.py`` and the outcome codes of ``../model.py``: after an edit there, cached kernels
    would go on running the old code. A digest of those files is
    kept beside the cache; when it changes, the cached kernels of this package are dropped and
    numba recompiles them. (With ``NUMBA_CACHE_DIR`` set, clear that folder by hand instead.)"""
    import hashlib
    import os
    from pathlib import Path

    here = Path(__file__).parent
    digest = hashlib.sha256()
    for src in (here / "_core.py", here / "_call.py", here.parent / "schedules.py",
                here.parent / "model.py"):
        try:
            digest.update(src.read_bytes())
        except OSError:
            return
    cache = here / "__pycache__"
    stamp = cache / "kernel-helpers.sha256"
    try:
        if stamp.read_text() == digest.hexdigest():
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for f in cache.glob("*.nb[ic]"):
            f.unlink(missing_ok=True)
        tmp = cache / f".{stamp.name}.{os.getpid()}"
        tmp.write_text(digest.hexdigest())
        os.replace(tmp, stamp)
    except OSError:  # a read-only install: numba then caches elsewhere, or not at all
        pass


_clear_stale_kernel_cache()
