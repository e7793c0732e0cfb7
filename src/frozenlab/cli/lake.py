"""``frozenlab show`` and ``frozenlab play``: the lake as text and pictures, and the robot moved
by hand in the tkinter window."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Annotated

import typer

from ..maps import LakeMap
from ..model import ACTION_NAMES, GOAL_STATE, resolve_rewards
from ._app import CLIError, app

MapOpt = Annotated[
    str | None,
    typer.Option("--map", help="Built-in map (4x4, 8x8, 10x10) or a file of S/F/H/G rows "
                 "[default: 4x4]."),
]
RewardsOpt = Annotated[
    str,
    typer.Option("--rewards", help="original, reshaped, or GOAL,HOLE,STEP (three numbers)."),
]


def _rewards(text: str) -> tuple[float, float, float]:
    """``original``, ``reshaped`` or ``goal,hole,step``, read by :func:`resolve_rewards`."""
    try:
        return resolve_rewards(text)
    except ValueError:
        raise CLIError(f"--rewards {text!r}: expected original, reshaped or three finite "
                       "numbers GOAL,HOLE,STEP") from None


def _cell(cell: int) -> int:
    from ..render import MAX_CELL, MIN_CELL

    if not MIN_CELL <= cell <= MAX_CELL:
        raise CLIError(f"--cell {cell}: expected a pixel size from {MIN_CELL} to {MAX_CELL}")
    return cell


def _writable(path: Path | None, option: str, suffix: str) -> Path | None:
    """Check before any work that ``path`` can be written, so a bad path writes nothing."""
    if path is None:
        return None
    if path.suffix.lower() != suffix:
        raise CLIError(f"{option} {str(path)!r}: expected a file name ending in {suffix}")
    parent = path.parent
    if not parent.is_dir():
        raise CLIError(f"{option} {str(path)!r}: directory {str(parent)!r} does not exist")
    if path.is_dir():
        raise CLIError(f"{option} {str(path)!r}: is a directory")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise CLIError(f"{option} {str(path)!r}: not writable")
    return path


def _load_policy(path: Path):
    """The training result saved at ``path`` (see ``frozenlab.training.TrainingResult``)."""
    if not path.is_file():
        raise CLIError(f"--policy {str(path)!r}: no such file")
    from ..training import TrainingResult
    try:
        return TrainingResult.load(path)
    except (OSError, ValueError, KeyError) as exc:
        raise CLIError(f"--policy {str(path)!r}: not a training result ({exc})") from None


def _rewards_text(rewards: tuple[float, float, float]) -> str:
    goal, hole, step = rewards
    return f"rewards: goal {goal:+g}, hole {hole:+g}, step {step:+g}"


@app.command(short_help="Print a lake; draw it, a saved policy's path, a GIF.")
def show(
    map: MapOpt = None,  # noqa: A002
    rewards: RewardsOpt = "original",
    out: Annotated[
        Path | None, typer.Option("--out", help="Write the picture here (.png).")
    ] = None,
    cell: Annotated[int, typer.Option("--cell", help="Pixels per tile side (8-512).")] = 48,
    policy: Annotated[
        Path | None,
        typer.Option("--policy", help="A saved training result: draw its greedy path "
                     "(PNG to --out, default <policy stem>_path.png beside it)."),
    ] = None,
    gif: Annotated[
        Path | None, typer.Option("--gif", help="With --policy: also write the robot following "
                                  "the greedy policy as a GIF.")
    ] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the facts as JSON.")] = False,
) -> int:
    """Print a lake as text (rows, shape, holes, shortest path) and optionally draw it."""
    from .. import render, rollout

    scheme = _rewards(rewards)
    cell = _cell(cell)
    if gif is not None and policy is None:
        raise CLIError("--gif: needs --policy (the policy whose path to record)")
    result = None
    if policy is not None:
        # Hook for training results: TrainingResult.load(path) gives .greedy_policy(),
        # .model (TabularModel) and .lake.
        if out is None:
            out = policy.with_name(f"{policy.stem}_path.png")
        _writable(out, "--out", ".png")
        _writable(gif, "--gif", ".gif")
        result = _load_policy(policy)
        lake = result.lake if result.lake is not None else result.model.lake
        if lake is None:
            raise CLIError(f"--policy {str(policy)!r}: its model {result.model.name} has no lake "
                           "map to draw")
        if map is not None and LakeMap.resolve(map) != lake:
            raise CLIError(f"--map {map!r}: differs from the lake of --policy {str(policy)!r}; "
                           "leave out --map")
    else:
        _writable(out, "--out", ".png")
        lake = LakeMap.resolve("4x4" if map is None else map)

    facts = {
        "map": map or (None if result is not None else "4x4"),
        "rows": list(lake.rows),
        "shape": list(lake.shape),
        "holes": lake.n_holes,
        "shortest_path": lake.shortest_path_length(),
        "rewards": list(scheme),
    }
    path = None
    if result is not None:
        greedy = result.greedy_policy()
        path = rollout.policy_path(result.model, greedy)
        model = result.model
        end = path[-1]
        if model.terminal[end] and model.state_kind[end] == GOAL_STATE:
            facts["greedy_path"] = {"moves": len(path) - 1, "reaches_goal": True}
        else:
            facts["greedy_path"] = {"moves": None, "reaches_goal": False,
                                    "ends": "hole" if model.terminal[end] else "loop"}
        if not model.is_deterministic:  # the path is the intended moves; say what they give
            from ..planning import evaluate_policy

            evaluation = evaluate_policy(model, greedy, result.config["gamma"])
            facts["greedy_path"]["intended_moves_only"] = True
            facts["slip"] = model.slip
            facts["success_probability"] = evaluation.success_start
        facts["path_states"] = path

    if out is not None:
        frame = render.lake_frame(lake, robot=None, cell=cell, path=path)
        render.save_png(frame, out)
        facts["out"] = str(out)
    if gif is not None:
        if result is None:  # refused above already; kept so the check sits next to its use
            raise CLIError("--gif: needs --policy (the policy whose path to record)")
        rollout.record_policy(result.model, result.greedy_policy(), path=gif, cell=cell)
        facts["gif"] = str(gif)

    if json_out:
        typer.echo(json.dumps(facts))
        return 0
    text = render.lake_text(lake, robot=False, path=path).strip("\n")
    typer.echo(text)
    nrows, ncols = lake.shape
    typer.echo(f"lake {nrows}x{ncols}: {lake.n_holes} holes, shortest path "
               f"{lake.shortest_path_length()} moves")
    typer.echo(_rewards_text(scheme))
    if "greedy_path" in facts:
        gp = facts["greedy_path"]
        head = "greedy path" if "slip" not in facts else \
            f"greedy path of the intended moves (the lake slips with probability {facts['slip']:g})"
        if gp["reaches_goal"]:
            typer.echo(f"{head}: {gp['moves']} moves to the goal")
        else:
            typer.echo(f"{head}: does not reach the goal (ends in a {gp['ends']})")
        if "slip" in facts:
            typer.echo(f"the policy reaches the goal with probability "
                       f"{facts['success_probability']:.4g} (exact, with the slips)")
    for key in ("out", "gif"):
        if key in facts:
            typer.echo(f"wrote {facts[key]}")
    return 0


KEYS = {"Left": 0, "Down": 1, "Right": 2, "Up": 3}


class PlaySession:
    """The keyboard game of ``frozenlab play``: arrow keys move the robot, R resets, Q or
    Escape quits. Driven by :meth:`press` (the window's key bindings call it)."""

    def __init__(self, env, window):
        self.env = env
        self.window = window
        self.total = 0.0
        self.message = ""
        self.reset()

    def reset(self) -> None:
        self.env.reset()
        self.total = 0.0
        self.message = "arrow keys move, R resets, Q quits"
        self.window.show(self.env.s, title=self.title())

    def title(self) -> str:
        env = self.env
        text = f"frozenlab play — step {env.steps}, return {self.total:+g}"
        return f"{text} — {self.message}" if self.message else text

    def press(self, keysym: str) -> bool:
        """Handle one key; return False when the game should end."""
        key = keysym.capitalize() if len(keysym) == 1 else keysym
        if key in ("Q", "Escape"):
            self.window.close()
            return False
        if key == "R":
            self.reset()
            return True
        if key not in KEYS:
            return True
        env = self.env
        if env.done:
            self.message = f"episode over ({env.outcome}); press R to play again"
        else:
            a = KEYS[key]
            if env.masked and not env.model.valid[env.s, a]:
                self.message = f"{ACTION_NAMES[a]} is not a valid move here"
            else:
                _, reward, terminated, truncated, _ = env.step(a)
                self.total += reward
                self.message = f"{ACTION_NAMES[a]}: reward {reward:+g}"
                if terminated or truncated:
                    outcome = {"goal": "reached the frisbee!", "hole": "fell into a hole",
                               "timeout": "out of steps"}[env.outcome]
                    self.message = f"{outcome} reward {reward:+g}; R to play again"
        self.window.show(env.s, title=self.title())
        return True


@app.command(short_help="Move the robot in a window with the arrow keys.")
def play(
    map: MapOpt = None,  # noqa: A002
    slip: Annotated[float, typer.Option("--slip", help="Probability of sliding sideways.")] = 0.0,
    rewards: RewardsOpt = "original",
    actions: Annotated[str, typer.Option("--actions", help="all or valid.")] = "all",
    cell: Annotated[int, typer.Option("--cell", help="Pixels per tile side (8-512).")] = 64,
) -> int:
    """Open the lake in a window and move the robot with the arrow keys (R resets, Q quits)."""
    from ..env import FrozenLakeEnv
    from ..window import LakeWindow

    scheme = _rewards(rewards)
    cell = _cell(cell)
    if actions not in ("all", "valid"):
        raise CLIError(f"--actions {actions!r}: expected all or valid")
    if not 0.0 <= slip <= 1.0:
        raise CLIError(f"--slip {slip}: expected a probability from 0 to 1")
    lake = LakeMap.resolve("4x4" if map is None else map)
    env = FrozenLakeEnv(map=lake, rewards=scheme, actions=actions, slip=slip)
    try:
        window = LakeWindow(env.lake, cell=cell, title="frozenlab play")
    except RuntimeError as exc:
        raise CLIError(f"play: {exc}") from None
    try:
        session = PlaySession(env, window)

        def on_key(event):
            if not session.press(event.keysym):
                window.root.quit()

        window.bind("<Key>", on_key)
        window.mainloop()
    finally:
        window.close()
        env.close()
    return 0
