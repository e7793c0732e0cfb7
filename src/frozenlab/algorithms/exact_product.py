"""Exact products for Double Q's tiny values: ``mul_exact(c, x)`` is ``c * x`` bit for bit,
without the CPU's slow path for a subnormal operand.

On this package's 10x10 workload the tables of some Double Q seeds keep values of 1 to a few
hundred units of 2⁻¹⁰⁷⁴ (subnormals: values that shrink geometrically toward 0 under updates and
stay once α · error rounds to 0), and the CPU multiplies a subnormal about 60 times slower than a
normal float; the kernel's two products of an update go through :func:`mul_exact`, which keeps
its results bit-identical at 2-3x the speed on those seeds. It works on the bits of a float, which
numba reaches through two LLVM bitcasts (:func:`bits`, :func:`from_bits`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from .jit import HELPER

__all__ = ["bits", "from_bits", "mul_exact", "product_error"]


def _bitcast(source, target):
    """A numba intrinsic that reinterprets the bits of a ``source`` value as a ``target``
    (the same width; no conversion)."""

    @intrinsic
    def reinterpret(typingctx, x):
        if x != source:
            return None

        def codegen(context, builder, sig, args):
            return builder.bitcast(args[0], context.get_value_type(target))

        return target(source), codegen

    return reinterpret


# As the kernel calls them (the typing context is numba's argument): the bits of a float64
# as an int64, and the float64 whose bits are an int64.
bits = cast("Callable[[float], np.int64]", _bitcast(types.float64, types.int64))
from_bits = cast("Callable[[np.int64], float]", _bitcast(types.int64, types.float64))

_ABS_BITS = np.int64(0x7FFFFFFFFFFFFFFF)
_SIGN_BIT = np.int64(-0x8000000000000000)
_TINY_END = np.int64(1 << 53)  # the bits of 2**-1021: below it the unit is 2**-1074
_TWO52 = 4503599627370496.0
_SPLIT = 134217729.0  # 2**27 + 1


@njit(cache=True, error_model="numpy")  # called, not inlined: a rare path
def product_error(a, b, p):
    """a · b - p exactly, for p = fl(a · b) (Dekker's product with Veltkamp's splitting, in
    plain multiplications and additions: exact when no partial product underflows, as here,
    where 2⁻⁵⁴ <= a <= 1 <= b < 2⁵³)."""
    t = _SPLIT * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLIT * b
    bh = t - (t - b)
    bl = b - bh
    return ((ah * bh - p) + ah * bl + al * bh) + al * bl


@njit(**HELPER)
def mul_exact(c, x):
    """``c * x``, bit for bit, without the CPU's slow path for a tiny ``x``.

    A multiplication with a subnormal operand or result takes a microcode assist (about 40 ns
    on the Xeon this was measured on, against under 1 ns; additions and comparisons of
    subnormals take none), and Double Q's tables hold subnormal values on some seeds. Below
    2⁻¹⁰²¹ (subnormals and the first normal binade) every float64 is a whole number u of units
    2⁻¹⁰⁷⁴ and its bits, without the sign, are u itself; for |c| <= 1 the product is then
    round-half-even(|c| · u) units, with the sign of c times x. |c| · u is computed in normal
    floats (p, correctly rounded) and rounded to an integer by adding and subtracting 2⁵²;
    rounding is monotone and every half-integer below 2⁵² is a float, so p lies on the same
    side of each half-integer as the exact product unless p is one; then the sign of the exact
    error of p (``product_error``) decides, and a zero error is a true tie, rounded to even.
    At or above 2⁵² units p is already a whole number. Everything else goes to the hardware:
    x zero or not tiny, |c| > 1, NaN."""
    bx = bits(x)
    ux = bx & _ABS_BITS
    ac = abs(c)
    if ux == 0 or ux >= _TINY_END or not ac <= 1.0:
        return c * x
    u = float(ux)
    p = ac * u
    if p < _TWO52:
        r = (p + _TWO52) - _TWO52
        d = r - p
        if d == 0.5 or d == -0.5:
            # p is a half-integer: the sign of the exact error |c| · u - p decides
            err = product_error(ac, u, p)
            if err > 0.0:
                r = p + 0.5
            elif err < 0.0:
                r = p - 0.5
    else:
        r = p
    return from_bits(np.int64(r) | ((bits(c) ^ bx) & _SIGN_BIT))
