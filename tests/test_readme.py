"""What the README states about the package's constants is what the package holds."""

from __future__ import annotations

from pathlib import Path

from frozenlab.model import REWARD_SCHEMES

README = Path(__file__).parents[1] / "README.md"


def test_the_readme_states_the_rewards_of_the_environments():
    text = " ".join(README.read_text(encoding="utf-8").split())
    goal, hole, step = REWARD_SCHEMES["original"]
    assert f"the original reward (+{goal:g} at the frisbee, {hole:g} in a hole, {step:g} a step)" \
        in text
    goal, hole, step = REWARD_SCHEMES["reshaped"]
    assert f"a reshaped reward (+{goal:g}, {hole:g}, {step:g} a step)" in text
