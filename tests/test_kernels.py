"""The compiled kernels as compiled code: their calling convention, the actions they may take, and
the numba option their speed depends on."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from numba import njit

from frozenlab.algorithms import ALGORITHMS, jit
from frozenlab.algorithms.arguments import prepare
from frozenlab.algorithms.jit import KERNEL
from frozenlab.algorithms.kernels import KERNELS
from frozenlab.model import FAIL, TabularModel
from frozenlab.schedules import Schedule
from frozenlab.training import train

# A lake without holes, so that in a normal run no episode can end in FAIL.
OPEN_LAKE = ["SFFF", "FFFF", "FFFF", "FFFG"]


def _trap_invalid_actions(model: TabularModel) -> TabularModel:
    """The same model, except that every masked-out (invalid) action falls into a hole with a
    reward of -1000: a learner that ever takes one leaves a FAIL outcome in its trace."""
    outcome = model.outcome.copy()
    reward = model.reward.copy()
    invalid = ~model.valid
    outcome[invalid, 0] = FAIL
    reward[invalid, 0] = -1000.0
    return dataclasses.replace(model, outcome=outcome, reward=reward, name="trapped open lake")


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_learners_never_take_an_invalid_action(algorithm):
    model = _trap_invalid_actions(TabularModel.from_lake(OPEN_LAKE, actions="valid"))
    assert (~model.valid).sum() == 16  # 4 edges of 4 cells each
    # ε = 1 throughout: every action is exploratory, the case where a mask slip would show first;
    # then a greedy phase, where ties among all-equal Q values are broken at random.
    for epsilon in (1.0, Schedule.linear(1.0, 0.0, 300)):
        result = train(algorithm, model, episodes=600, seed=3, epsilon=epsilon, q_init=0.25,
                       max_steps=50)
        assert not np.any(result.outcomes == FAIL), algorithm
        assert result.returns.min() > -1000
        # An invalid action is never updated either: it keeps its initial value (Double Q
        # reports (Q1 + Q2) / 2 of two tables that each start at half of q_init).
        never = ~model.valid & ~model.terminal[:, None]
        initial = 0.125 if algorithm == "double_q" else 0.25
        np.testing.assert_array_equal(result.q[never], initial)
        assert result.steps > 600  # the runs did move


def test_the_trap_catches_a_learner_that_ignores_the_mask():
    """The check above can fail: the same model with every action offered (the mask off) sends
    a random walker into the trap."""
    trapped = _trap_invalid_actions(TabularModel.from_lake(OPEN_LAKE, actions="valid"))
    unmasked = dataclasses.replace(trapped, valid=np.ones_like(trapped.valid))
    result = train("q_learning", unmasked, episodes=200, seed=3, epsilon=1.0, max_steps=50)
    assert np.any(result.outcomes == FAIL)


def _kernel_ir(algorithm: str, **options) -> str:
    """The LLVM IR of a fresh (uncached) compilation of ``algorithm``'s kernel with the given
    options on top of the kernels' own, for the argument types ``train()`` passes."""
    model = TabularModel.from_lake("4x4")
    q = np.zeros((model.n_states, model.n_actions))
    env, params, books, work = prepare(
        algorithm, model, q, episodes=3, cut_length=20, gamma=0.99, epsilon=Schedule.constant(0.5),
        alpha=Schedule.constant(0.1), check_every=1)
    opts = {k: v for k, v in KERNEL.items() if k != "cache"} | options
    kernel = njit(**opts)(KERNELS[algorithm].py_func)
    kernel(env, params, q, np.array([1, 2, 3, 4], dtype=np.uint64), books, work)
    (ir,) = kernel.inspect_llvm().values()
    return ir


def _variable_memsets(ir: str) -> int:
    """The memsets of a size known only at run time in ``ir`` (those of a fixed size are
    numba's own small structs)."""
    return sum(1 for line in ir.splitlines() if "call void @llvm.memset" in line
               and not re.search(r"i64 \d+, i1", line))


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["mc", "sarsa", "q_learning", "double_q"])
def test_kernels_compile_without_reference_counting_or_memset(algorithm):
    """``_nrt=False`` (a private numba option, see ``jit.KERNEL``) keeps numba's reference
    counting out of the kernels, which made them about 4x faster. If a numba upgrade stops
    honouring it, this fails instead of the kernels silently slowing down. (Q-learning and
    Expected SARSA share one kernel.)

    The same compilation (the exact check on a slippery lake is in every kernel's code): the
    check clears its band and counts without a loop of plain stores, which LLVM turns into a
    memset whose ``rep stosb`` (glibc, from 2 kB) slowed the learning after each check by more
    than the check cost (benchmarks/README.md), so the IR holds no memset of run-time size."""
    ir = _kernel_ir(algorithm)
    assert "NRT_incref" not in ir and "NRT_decref" not in ir
    assert _variable_memsets(ir) == 0


@pytest.mark.slow
def test_the_memset_check_can_fail():
    """A loop of plain stores compiles to a memset of run-time size, which the check finds."""
    @njit(error_model="numpy", _nrt=False)
    def clear(a):
        for i in range(a.shape[0]):
            a[i] = 0.0

    clear(np.ones(5))
    (ir,) = clear.inspect_llvm().values()
    assert _variable_memsets(ir) == 1


@pytest.mark.slow
def test_the_reference_counting_check_can_fail():
    """With the runtime on, the same kernel is full of incref/decref calls: the check above
    looks at the right thing."""
    ir = _kernel_ir("sarsa", _nrt=True)
    assert "NRT_incref" in ir and "NRT_decref" in ir


def test_q_learning_and_expected_sarsa_share_a_kernel_but_not_a_target():
    assert KERNELS["q_learning"] is KERNELS["expected_sarsa"]
    a = train("q_learning", "4x4", episodes=300, seed=1)
    b = train("expected_sarsa", "4x4", episodes=300, seed=1)
    assert not np.array_equal(a.q, b.q)


def test_the_c_loop_of_the_benchmark_does_the_q_learning_kernels_work(tmp_path):
    """benchmarks/qlearning_loop.c is the yardstick of the kernels' speed: it must do the same
    work, which it shows by giving the kernel's Q table and trace bit for bit."""
    import shutil
    import sys
    from pathlib import Path

    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        import bench_c_loop
    finally:
        sys.path.pop(0)
    exe = bench_c_loop.build(shutil.which("cc"), tmp_path)
    model = TabularModel.from_lake("10x10")
    _, q, outcomes, lengths, returns, greedy = bench_c_loop.run_c(exe, model, 3000, 5, tmp_path)
    ref = bench_c_loop.run_learner("q_learning", model, 3000, 5)
    np.testing.assert_array_equal(q, ref.q)
    np.testing.assert_array_equal(outcomes, ref.outcomes)
    np.testing.assert_array_equal(lengths, ref.lengths)
    np.testing.assert_array_equal(returns, ref.returns)
    np.testing.assert_array_equal(greedy, ref.greedy_lengths)
    assert (outcomes == 1).any() and (greedy > 0).any()  # it did learn something


def test_a_changed_source_gives_a_new_cache_directory(tmp_path):
    """numba keys a kernel's cache on the kernel's own file; the kernels' directory is keyed on
    all the sources they compile in, so an edit of a helper's file sends numba to a new, empty
    directory. A user's NUMBA_CACHE_DIR is kept as the base, and a child process that inherits
    the variable set by its parent finds the same directory, not one nested inside it."""
    helper, kernel = tmp_path / "helper.py", tmp_path / "kernel.py"
    helper.write_text("def h(): return 1\n")
    kernel.write_text("def k(): return h()\n")
    before = jit.sources_digest([helper, kernel])
    assert jit.sources_digest([helper, kernel]) == before
    helper.write_text("def h(): return 2\n")
    after = jit.sources_digest([helper, kernel])
    assert after != before
    user = tmp_path / "user-cache"
    environ = {"NUMBA_CACHE_DIR": str(user)}
    old, new = jit.cache_dir(before, environ), jit.cache_dir(after, environ)
    assert old == user / f"{jit.CACHE_PREFIX}{before}" and old.is_dir()
    assert new == user / f"{jit.CACHE_PREFIX}{after}" and new != old
    assert jit.cache_dir(after, {"NUMBA_CACHE_DIR": str(new)}) == new  # inherited: not nested


def test_the_digest_covers_the_sources_the_kernels_compile_in():
    names = {p.name for p in jit.kernel_sources()}
    assert {"core.py", "jit.py", "td_control.py", "double_q.py", "schedules.py",
            "model.py"} <= names
    assert jit.CACHE_DIR is not None and jit.CACHE_DIR.name == (
        jit.CACHE_PREFIX + jit.sources_digest(jit.kernel_sources()))


@pytest.mark.slow
def test_a_kernel_compiles_into_the_kernels_cache_directory(tmp_path):
    """Under a user's NUMBA_CACHE_DIR, the kernels' compiled functions are cached in the
    kernels' directory inside it. Shown with the smallest of them, the schedules' formula (in
    seconds, where a learner's kernel compiles in about twenty): every one is decorated in
    ``frozenlab.algorithms`` after ``jit`` has set the directory."""
    import os
    import subprocess
    import sys

    code = ("from frozenlab.algorithms import jit, core\n"
            "core.schedule_value(0, 1.0, 0.0, 0.0, 0)\n"
            "print(jit.CACHE_DIR)\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout
    cache = type(tmp_path)(out.strip().splitlines()[-1])
    assert cache == tmp_path / (jit.CACHE_PREFIX + jit.sources_digest(jit.kernel_sources()))
    assert list(cache.rglob("schedules.schedule_value-*.nbi")) and list(cache.rglob("*.nbc"))
