"""Double Q's fast paths against the code they replace, bit for bit, on constructed inputs: the
exact multiplication for tiny operands (``exact_product.mul_exact``) against the hardware's product
(subnormals, the first normal binade, both signs, products whose rounding is a tie, the operands
it leaves to the hardware), and the bootstrap read (``double_q.bootstrap_value``) against
``QO[s, greedy_random_tie(QL, s)]`` and its random draws."""

from __future__ import annotations

import numpy as np
from numba import njit

from frozenlab.algorithms.arguments import Env
from frozenlab.algorithms.core import greedy_random_tie
from frozenlab.algorithms.double_q import bootstrap_value
from frozenlab.algorithms.exact_product import mul_exact

TINY = np.finfo(np.float64).tiny  # 2**-1022


@njit(cache=False)
def _mul_all(c, x, out):
    for i in range(c.shape[0]):
        out[i] = mul_exact(c[i], x[i])


def _mismatches(c: np.ndarray, x: np.ndarray) -> int:
    """How many of mul_exact(c, x) differ in their bits from numpy's c * x (IEEE, round to
    nearest even, subnormals kept)."""
    c, x = np.ascontiguousarray(c, np.float64), np.ascontiguousarray(x, np.float64)
    out = np.empty_like(x)
    _mul_all(c, x, out)
    with np.errstate(invalid="ignore", over="ignore"):
        ref = c * x
    return int(np.count_nonzero(out.view(np.int64) != ref.view(np.int64)))


def _units(rng, n, high=1 << 53):
    """Floats of n random whole numbers of units 2**-1074 below ``high`` (the bits are the
    units), with random signs: subnormals below 2**52, the first normal binade above."""
    u = rng.integers(0, high, n, dtype=np.int64)
    return u.view(np.float64) * rng.choice([-1.0, 1.0], n)


def test_subnormal_and_first_binade_operands():
    rng = np.random.default_rng(0)
    x = _units(rng, 200_000)
    assert np.count_nonzero((x != 0) & (np.abs(x) < TINY)) > 90_000  # mostly subnormal
    for c in (0.99, 0.05, 0.5, 0.25, 1.0, 0.0, -0.0, -0.3, 2.0**-60):
        assert _mismatches(np.full(x.size, c), x) == 0, c
    assert _mismatches(rng.uniform(-1.0, 1.0, x.size), x) == 0
    small = _units(rng, 200_000, high=64)  # a few units: products round to 0, 1, 2, ...
    assert _mismatches(rng.uniform(-1.0, 1.0, small.size), small) == 0


def test_products_whose_rounding_is_a_tie():
    rng = np.random.default_rng(1)
    n = 200_000
    # Exact ties: a dyadic c = k / 64 times a whole u is often exactly h + 1/2.
    u = rng.integers(1, 1 << 20, n, dtype=np.int64)
    c = rng.integers(1, 65, n) / 64.0
    assert np.count_nonzero((c * u) % 1.0 == 0.5) > 5_000
    assert _mismatches(c, u.view(np.float64)) == 0
    # Near ties: c = (h + 1/2) / u, so the product fl(c · u) is h + 1/2 while the exact one is
    # a little above or below it (as with γ = 0.99 and 50 units: 49.4999...).
    u = rng.integers(1, 1 << 40, n, dtype=np.int64).astype(np.float64)
    h = np.floor(rng.uniform(0.0, 1.0, n) * u)
    c = (h + 0.5) / u
    keep = (c <= 1.0) & ((c * u) % 1.0 == 0.5) & (c * u < 2.0**52)
    assert keep.sum() > n // 4
    c, x = c[keep], u[keep].astype(np.int64).view(np.float64)
    assert _mismatches(c, x) == 0
    assert _mismatches(-c, x) == 0
    assert _mismatches(np.full(50, 0.99), np.full(50, 50 * 2.0**-1074)) == 0


def test_operands_left_to_the_hardware():
    specials = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, TINY, -TINY, 2 * TINY, 4 * TINY,
                         1.0, -1.0, 5e-324, -5e-324, 1e-300, 1e300])
    for c in (0.99, -0.5, 0.0, 1.0, 1.5, -3.0, np.inf, np.nan, 1e-310):
        assert _mismatches(np.full(specials.size, c), specials) == 0, c
    rng = np.random.default_rng(2)
    x = _units(rng, 10_000)
    assert _mismatches(rng.uniform(1.0, 4.0, x.size), x) == 0  # |c| > 1


# ----------------------------------------------------------------------------- bootstrap_value
@njit(cache=False)
def _both(QL, QO, env, st_new, st_old, out):
    """For each state s: bootstrap_value's result and the value the old code read,
    QO[s, greedy_random_tie(QL, s)], each with its own copy of the generator."""
    for s in range(QL.shape[0]):
        out[s, 0] = bootstrap_value(QL, QO, s, env, st_new)
        out[s, 1] = QO[s, greedy_random_tie(QL, s, env, st_old)]


def _rows(rng, n, n_actions):
    """QL and QO rows built to hit every case: ties among all or some actions of QL (zeros, a
    repeated value, a repeated subnormal, NaN beside them), QO equal or not at the maximisers
    (including +0 against -0, which compare equal but are different bits), some actions
    masked, and a row with no valid action."""
    levels = np.array([0.0, -0.0, 5e-324, 3 * 5e-324, 0.5, -1.0, np.nan])
    QL = levels[rng.integers(0, 6, (n, n_actions))]
    QL[rng.random((n, n_actions)) < 0.02] = np.nan
    QO = levels[rng.integers(0, 4, (n, n_actions))]
    same = rng.random(n) < 0.5
    QO[same] = QO[same, :1]  # QO constant on the row
    valid = rng.random((n, n_actions)) < 0.8
    valid[0] = False
    return QL, QO, valid


def test_bootstrap_value_is_the_old_read_with_the_same_draws():
    rng = np.random.default_rng(3)
    for n_actions in (1, 2, 4, 6):
        n = 4000
        QL, QO, valid = _rows(rng, n, n_actions)
        zi, zf = np.zeros(1, np.int64), np.zeros(1)
        env = Env(next_state=zi, cum_prob=zf, reward=zf, outcome=np.zeros(1, np.int8),
                  valid=valid.ravel(), start_cum=zf, n_actions=n_actions, n_outcomes=1,
                  start_state=0)
        st_new = np.array([11, 22, 33, 44], np.uint64)
        st_old = st_new.copy()
        out = np.empty((n, 2))
        _both(QL, QO, env, st_new, st_old, out)
        np.testing.assert_array_equal(out[:, 0].view(np.int64), out[:, 1].view(np.int64))
        np.testing.assert_array_equal(st_new, st_old)  # the same random numbers were drawn
        assert not np.array_equal(st_new, [11, 22, 33, 44])
    # The rows did hold the cases: ties with QO equal, ties with QO different, ±0 in QO.
    assert np.isnan(QL).any() and (np.signbit(QO) & (QO == 0)).any()
