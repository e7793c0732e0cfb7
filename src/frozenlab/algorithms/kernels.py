"""Which kernel runs which learner, and the call: ``run(algorithm, env, params, q, rng, books,
work)`` with the arguments :func:`.arguments.prepare` built.

Importing this module imports numba and loads (or compiles, on first use) the kernels: the
package imports it only where a kernel runs (``training.train()``).
"""

from __future__ import annotations

import numpy as np

from . import double_q, monte_carlo, sarsa, td_control
from .arguments import Books, Env, Params, Work

__all__ = ["KERNELS", "run"]

#: The compiled kernel of each canonical algorithm name (Q-learning and Expected SARSA share
#: one: ``Params.target`` tells them apart).
KERNELS = {"mc": monte_carlo.mc_kernel, "sarsa": sarsa.sarsa_kernel,
           "q_learning": td_control.td_control_kernel,
           "expected_sarsa": td_control.td_control_kernel,
           "double_q": double_q.double_q_kernel}


def run(algorithm: str, env: Env, params: Params, q: np.ndarray, rng: np.ndarray, books: Books,
        work: Work) -> None:
    """Run the kernel of ``algorithm``: ``q``, ``rng``, ``books`` and ``work`` change in place."""
    KERNELS[algorithm](env, params, q, rng, books, work)
