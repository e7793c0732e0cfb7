"""Compiled: a distribution moved ``n`` steps along a Markov chain, for several ``n`` at once
(:func:`advance`), by repeated squaring of the chain's matrix on one core.

Imported only when the report measures long episodes (:mod:`.long_episodes`): it imports numba.
NumPy's ``@`` would call the BLAS library, whose threads, on a machine whose cores are busy
(the report draws its figures on every core meanwhile), took 10 ms or more for one product of
two 102 × 102 matrices here, where this loop takes about 0.3 ms.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..algorithms import jit

__all__ = ["advance"]

#: Cached in the kernels' directory (importing ``algorithms.jit`` points numba at it, before
#: anything here is decorated), with the kernels' error model.
_OPTIONS = {"cache": True, "error_model": jit.KERNEL["error_model"]}


@njit(**_OPTIONS)
def _square(a, out):
    """``out = a @ a`` (i-k-j order, so the inner loop runs along rows)."""
    n = a.shape[0]
    out[:, :] = 0.0
    for i in range(n):
        for k in range(n):
            x = a[i, k]
            if x != 0.0:
                for j in range(n):
                    out[i, j] += x * a[k, j]


@njit(**_OPTIONS)
def _times(v, a, out):
    """``out = v @ a`` for a row vector ``v``."""
    n = a.shape[0]
    out[:] = 0.0
    for k in range(n):
        x = v[k]
        if x != 0.0:
            for j in range(n):
                out[j] += x * a[k, j]


@njit(**_OPTIONS)
def advance(start, m, steps):
    """Rows ``start @ m ** steps[i]`` for each entry of ``steps`` (positive integers): binary
    exponentiation, the squarings of ``m`` shared by every entry."""
    n = m.shape[0]
    out = np.empty((steps.size, n))
    rest = steps.copy()
    for i in range(steps.size):
        out[i, :] = start
    power = m.copy()
    scratch = np.empty((n, n))
    row = np.empty(n)
    while rest.max() > 0:
        for i in range(steps.size):
            if rest[i] & 1:
                _times(out[i], power, row)
                out[i, :] = row
            rest[i] >>= 1
        if rest.max() > 0:
            _square(power, scratch)
            power[:, :] = scratch
    return out
