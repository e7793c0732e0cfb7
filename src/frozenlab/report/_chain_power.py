"""Compiled: a distribution moved ``n`` steps along a Markov chain (:func:`advance`), by the
chain's matrix squared again and again (:func:`squarings`, made once for every ``n`` up to a
bound), on one core.

Imported only when the report measures long episodes (:mod:`.long_episodes`): it imports numba.
NumPy's ``@`` would call the BLAS library, whose threads, on a machine whose cores are busy
(the report draws its figures on every core meanwhile), took 10 ms or more for one product of
two 102 × 102 matrices here, where this loop takes about 0.3 ms.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..algorithms import jit

__all__ = ["squarings", "advance"]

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
def squarings(m, steps):
    """``m`` to the powers 1, 2, 4, ..., up to the highest power of 2 not above ``steps``
    (a positive integer): shape (bits, n, n)."""
    n = m.shape[0]
    bits = 0
    rest = steps
    while rest > 0:
        bits += 1
        rest >>= 1
    out = np.empty((bits, n, n))
    out[0] = m
    for b in range(1, bits):
        _square(out[b - 1], out[b])
    return out


@njit(**_OPTIONS)
def advance(v, powers, steps):
    """``v @ m ** steps`` from :func:`squarings` of ``m`` (taken for at least ``steps``)."""
    out = v.copy()
    row = np.empty(v.size)
    b = 0
    while steps > 0:
        if steps & 1:
            _times(out, powers[b], row)
            out[:] = row
        steps >>= 1
        b += 1
    return out
