"""Double Q-learning (Sutton & Barto, section 6.7; van Hasselt 2010).

    Loop for each step of episode:
        Choose A from S using the policy ε-greedy in Q1 + Q2
        Take action A, observe R, S'
        With probability 0.5:
            Q1(S,A) ← Q1(S,A) + α [R + γ Q2(S', argmax_a Q1(S',a)) − Q1(S,A)]
        else:
            Q2(S,A) ← Q2(S,A) + α [R + γ Q1(S', argmax_a Q2(S',a)) − Q2(S,A)]

The kernel's ``Q`` is Q1 + Q2 (``work.q1``, ``work.q2``) kept up to date (recomputed at each
update, never accumulated), so the behaviour policy and the greedy checks read one table; the
result reports (Q1 + Q2) / 2. The argmax inside the target breaks ties uniformly at random,
like the behaviour policy (``bootstrap_value``, which draws that random number but skips the
search for the drawn maximiser when the other table agrees at all of them).

On this package's 10x10 workload the tables of some seeds keep values of 1 to a few hundred
units of 2⁻¹⁰⁷⁴ (subnormals: values that shrink geometrically toward 0 under updates and stay
once α · error rounds to 0), and the CPU multiplies a subnormal about 60 times slower than a
normal float; the two products of an update go through ``mul_exact``, the hardware's product
bit for bit without that slow path.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from ._core import (
    CONTINUE,
    begin_greedy_checks,
    check_greedy,
    env_step,
    episode_rates,
    epsilon_greedy,
    note_update,
    record_episode,
    reset_state,
    rng_below,
    rng_next,
    rng_uniform,
    step_size,
)
from .jit import HELPER, KERNEL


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
_bits = cast("Callable[[float], np.int64]", _bitcast(types.float64, types.int64))
_from_bits = cast("Callable[[np.int64], float]", _bitcast(types.int64, types.float64))

_ABS_BITS = np.int64(0x7FFFFFFFFFFFFFFF)
_SIGN_BIT = np.int64(-0x8000000000000000)
_TINY_END = np.int64(1 << 53)  # the bits of 2**-1021: below it the unit is 2**-1074
_TWO52 = 4503599627370496.0
_SPLIT = 134217729.0  # 2**27 + 1


@njit(cache=True, error_model="numpy")  # called, not inlined: a rare path
def _product_error(a, b, p):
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
    error of p (``_product_error``) decides, and a zero error is a true tie, rounded to even.
    At or above 2⁵² units p is already a whole number. Everything else goes to the hardware:
    x zero or not tiny, |c| > 1, NaN."""
    bx = _bits(x)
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
            err = _product_error(ac, u, p)
            if err > 0.0:
                r = p + 0.5
            elif err < 0.0:
                r = p - 0.5
    else:
        r = p
    return _from_bits(np.int64(r) | ((_bits(c) ^ bx) & _SIGN_BIT))


@njit(**HELPER)
def bootstrap_value(QL, QO, s, env, st):
    """``QO[s, greedy_random_tie(QL, s, env, st)]``, drawing the same random numbers (one when
    QL(s, ·) has several maximisers), and skipping the search for the drawn maximiser when QO
    holds the same bits at all of them (the all-zero rows of a table that has learned nothing
    there): then any of them gives the same value.

    One pass over the valid actions, as in ``greedy_random_tie``, finds the maximum of QL(s, ·),
    its first maximiser and how many there are, and whether QO agrees bit for bit at all of
    them."""
    nA, valid = env.n_actions, env.valid
    base = s * nA
    best = -np.inf
    best_a = -1
    count = 0
    same = True
    vb = _bits(0.0)
    for a in range(nA):
        if valid[base + a]:
            q = QL[s, a]
            if q > best:
                best, best_a, count, same = q, a, 1, True
                vb = _bits(QO[s, a])
            elif q == best:
                count += 1
                if _bits(QO[s, a]) != vb:
                    same = False
    if count == 1:
        return QO[s, best_a]
    if same:
        rng_next(st)  # the draw of rng_below(st, count)
        return QO[s, best_a]
    j = rng_below(st, count)
    for a in range(nA):
        if valid[base + a] and QL[s, a] == best:
            if j == 0:
                return QO[s, a]
            j -= 1
    return QO[s, best_a]  # not reached


@njit(**KERNEL)
def double_q_kernel(env, params, Q, st, trace, work):
    """Train ``work.q1``, ``work.q2`` and ``Q = q1 + q2`` in place for ``params.episodes``
    episodes of Double Q-learning; see :mod:`._call` for the arguments."""
    gamma = params.gamma
    Q1, Q2 = work.q1, work.q2
    nA = env.n_actions
    nSA = Q.shape[0] * nA
    base, dirty = begin_greedy_checks(work)
    for ep in range(params.episodes):
        epsilon, alpha_ep = episode_rates(params, ep)
        alpha_sum = 0.0
        S = reset_state(env, st)
        G = 0.0
        end = CONTINUE
        T = 0
        while params.max_steps > T:
            A = epsilon_greedy(Q, S, env, epsilon, st)
            S2, R, o = env_step(env, S, A, st)
            T += 1
            G += R
            # The coin decides which table learns; each table keeps its own visit counts.
            # Products go through mul_exact: the same bits, fast when an operand is tiny.
            if rng_uniform(st) < 0.5:
                alpha = step_size(params, alpha_ep, work, S * nA + A)
                target = R
                if o == CONTINUE:
                    target += mul_exact(gamma, bootstrap_value(Q1, Q2, S2, env, st))
                Q1[S, A] += mul_exact(alpha, target - Q1[S, A])
            else:
                alpha = step_size(params, alpha_ep, work, nSA + S * nA + A)
                target = R
                if o == CONTINUE:
                    target += mul_exact(gamma, bootstrap_value(Q2, Q1, S2, env, st))
                Q2[S, A] += mul_exact(alpha, target - Q2[S, A])
            alpha_sum += alpha
            q_old = Q[S, A]
            q_new = Q1[S, A] + Q2[S, A]
            # Most updates leave Q(S, A) as it was (a table still at 0, or a subnormal value
            # whose α · error rounds to 0); with the same bits, note_update would return
            # ``dirty`` unchanged (the greedy action at S is the same), so it is not asked.
            if _bits(q_new) != _bits(q_old):
                Q[S, A] = q_new
                dirty = note_update(dirty, Q, S, A, q_old, env, work, base)
            if o != CONTINUE:
                end = o
                break
            S = S2
        record_episode(trace, ep, end, T, G, alpha_sum, T)  # one update per move
        base, dirty = check_greedy(ep, Q, env, params, trace, work, base, dirty)
