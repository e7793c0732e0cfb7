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
