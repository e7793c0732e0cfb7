"""Pictures of the lake: frames as arrays, text, the tkinter window, GIFs and path figures.

The look is the report's: white ice with thin grey grid lines, black holes, a green circle for the
frisbee (the goal) and a red circle for the robot. Frames are drawn with numpy (circles
anti-aliased by sub-pixel coverage) and, for the red path arrows, with Pillow at four times the
size and then downsampled, so every picture is crisp at any cell size from 8 pixels up.

Nothing here needs matplotlib except :func:`path_figure`, which imports it when called; the
window imports tkinter only when it is opened.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from ._files import atomic_write
from .maps import LakeMap
from .model import ACTION_NAMES, CONTINUE, TabularModel

__all__ = [
    "ICE",
    "HOLE",
    "GRID",
    "FRISBEE",
    "ROBOT",
    "ARROW",
    "MIN_CELL",
    "lake_frame",
    "lake_text",
    "LakeWindow",
    "save_gif",
    "save_png",
    "policy_path",
    "record_policy",
    "path_figure",
]

# The report's colours (RGB).
ICE = (255, 255, 255)
HOLE = (0, 0, 0)
GRID = (170, 170, 170)
FRISBEE = (40, 170, 60)
ROBOT = (220, 30, 30)
ARROW = (220, 0, 0)

#: Radii as fractions of the cell side: the robot is a little smaller than the frisbee so a
#: robot on the goal shows as a red disc inside a green ring.
FRISBEE_RADIUS = 0.36
ROBOT_RADIUS = 0.28
MIN_CELL = 8
MAX_CELL = 512
SUPERSAMPLE = 4  # sub-pixels per pixel side for circle coverage and for the arrows

ARROWS_TEXT = "←↓→↑"  # one per action, in Gymnasium's order


# ---------------------------------------------------------------------------- helpers
def _as_lake(lake) -> LakeMap:
    """A :class:`LakeMap` from a map, a model or env that has one, a name, a path or rows."""
    if isinstance(lake, LakeMap):
        return lake
    base = getattr(lake, "unwrapped", lake)
    inner = getattr(base, "model", base)
    if isinstance(inner, TabularModel):
        if inner.lake is None:
            raise ValueError(f"lake: {inner.name} has no lake map to draw")
        return inner.lake
    return LakeMap.resolve(lake)


def _check_cell(cell) -> int:
    expected = f"expected an integer pixel size {MIN_CELL}..{MAX_CELL}"
    if isinstance(cell, bool) or not isinstance(cell, int | np.integer):
        raise ValueError(f"cell: {expected}, got {cell!r}")
    if not MIN_CELL <= int(cell) <= MAX_CELL:
        raise ValueError(f"cell: {expected}, got {cell}")
    return int(cell)


def _robot_cell(lake: LakeMap, robot) -> tuple[int, int] | None:
    """``None`` (the start), ``False`` (no robot), a state index or ``(row, col)``."""
    if robot is None:
        return lake.start
    if robot is False:
        return None
    nrows, ncols = lake.shape
    if isinstance(robot, int | np.integer) and not isinstance(robot, bool):
        s = int(robot)
        if not 0 <= s < nrows * ncols:
            raise ValueError(f"robot: state {s} is outside the {nrows}x{ncols} lake")
        return divmod(s, ncols)
    if isinstance(robot, Sequence) and len(robot) == 2:
        r, c = (int(v) for v in robot)
        if not (0 <= r < nrows and 0 <= c < ncols):
            raise ValueError(f"robot: (row {r}, column {c}) is outside the {nrows}x{ncols} lake")
        return r, c
    raise ValueError(f"robot: expected a state index or (row, col), got {robot!r}")


@lru_cache(maxsize=64)
def _disc_coverage(cell: int, radius: float) -> np.ndarray:
    """float (cell, cell): the share of each pixel inside a centred disc of ``radius * cell``.

    Each pixel is split into SUPERSAMPLE x SUPERSAMPLE sub-pixels; the coverage is the fraction
    of sub-pixel centres inside the circle. This is the anti-aliasing: edge pixels blend.
    """
    n = cell * SUPERSAMPLE
    centres = (np.arange(n) + 0.5) / SUPERSAMPLE - cell / 2  # sub-pixel centres, cell units
    inside = centres[:, None] ** 2 + centres[None, :] ** 2 <= (radius * cell) ** 2
    cover = inside.reshape(cell, SUPERSAMPLE, cell, SUPERSAMPLE).mean(axis=(1, 3))
    cover.setflags(write=False)
    return cover


def _blend_disc(img: np.ndarray, r: int, c: int, cell: int, radius: float, colour) -> None:
    """Paint an anti-aliased disc into cell (r, c) of ``img`` in place."""
    alpha = _disc_coverage(cell, radius)[..., None]
    y, x = r * cell, c * cell
    patch = img[y : y + cell, x : x + cell].astype(np.float64)
    patch = patch * (1.0 - alpha) + np.asarray(colour, dtype=np.float64) * alpha
    img[y : y + cell, x : x + cell] = np.rint(patch).astype(np.uint8)


def _line_width(cell: int) -> int:
    return max(1, round(cell / 48))


@lru_cache(maxsize=32)
def _background(lake: LakeMap, cell: int) -> np.ndarray:
    """The lake without the robot: ice, holes, grid lines and the frisbee (read-only)."""
    nrows, ncols = lake.shape
    grid = lake.grid
    img = np.empty((nrows * cell, ncols * cell, 3), dtype=np.uint8)
    img[:] = ICE
    for r, c in zip(*np.nonzero(grid == "H"), strict=True):
        img[r * cell : (r + 1) * cell, c * cell : (c + 1) * cell] = HOLE
    # Grid lines: every cell's top and left edge, plus the picture's bottom and right edge.
    w = _line_width(cell)
    for k in range(nrows):
        img[k * cell : k * cell + w, :] = GRID
    for k in range(ncols):
        img[:, k * cell : k * cell + w] = GRID
    img[-w:, :] = GRID
    img[:, -w:] = GRID
    gr, gc = lake.goal
    _blend_disc(img, gr, gc, cell, FRISBEE_RADIUS, FRISBEE)
    img.setflags(write=False)
    return img


def _draw_arrows(img: np.ndarray, ncols: int, cell: int, path: Sequence[int]) -> np.ndarray:
    """Red arrows from each cell centre of ``path`` to the next, drawn at SUPERSAMPLE times the
    size on a transparent layer, downsampled and composited (so they are anti-aliased)."""
    k = SUPERSAMPLE
    h, w = img.shape[:2]
    layer = Image.new("RGBA", (w * k, h * k), (0, 0, 0, 0))
    draw = ImageDraw.Draw(layer)
    width = max(k, round(cell * k * 0.06))
    head = cell * k * 0.22

    def centre(s):
        r, c = divmod(int(s), ncols)
        return np.array([(c + 0.5) * cell * k, (r + 0.5) * cell * k])

    for s0, s1 in zip(path[:-1], path[1:], strict=True):
        if s0 == s1:
            continue  # a move that bumps into the edge: nothing to draw
        a, b = centre(s0), centre(s1)
        u = (b - a) / np.linalg.norm(b - a)
        # Start a little off the centre so consecutive arrows do not merge into a line.
        tail, tip = a + u * cell * k * 0.12, b - u * cell * k * 0.12
        base = tip - u * head
        normal = np.array([-u[1], u[0]])
        draw.line([tuple(tail), tuple(base + u * width * 0.5)], fill=(*ARROW, 255), width=width)
        draw.polygon(
            [tuple(tip), tuple(base + normal * head * 0.55), tuple(base - normal * head * 0.55)],
            fill=(*ARROW, 255),
        )
    small = np.asarray(layer.resize((w, h), Image.Resampling.BOX), dtype=np.float64)
    alpha = small[..., 3:4] / 255.0
    out = img.astype(np.float64) * (1.0 - alpha) + small[..., :3] * alpha
    return np.rint(out).astype(np.uint8)


# ---------------------------------------------------------------------------- frames
def lake_frame(lake, robot=None, cell: int = 64, path: Sequence[int] | None = None) -> np.ndarray:
    """The lake as an RGB picture: ``uint8`` array of shape ``(rows * cell, cols * cell, 3)``.

    Args:
        lake: a :class:`LakeMap` (or a model/env with one, a built-in name, a file or rows).
        robot: the robot's state index or ``(row, col)``; ``None`` puts it on the start,
            ``False`` leaves it out.
        cell: pixels per cell side, 8 to 512.
        path: states visited in order; red arrows join consecutive cell centres (the report's
            path figures).
    """
    lake = _as_lake(lake)
    cell = _check_cell(cell)
    img = np.array(_background(lake, cell))  # a writable copy
    if path is not None and len(path) > 1:
        n = lake.n_states
        bad = [s for s in path if not 0 <= int(s) < n]
        if bad:
            raise ValueError(f"path: state {bad[0]} is outside the {lake.nrows}x{lake.ncols} lake")
        img = _draw_arrows(img, lake.ncols, cell, [int(s) for s in path])
    where = _robot_cell(lake, robot)
    if where is not None:
        _blend_disc(img, *where, cell, ROBOT_RADIUS, ROBOT)
    return img


def lake_text(
    lake,
    robot=None,
    last_action: int | None = None,
    *,
    color: bool = True,
    path: Sequence[int] | None = None,
) -> str:
    """The lake as text, as Gymnasium's ``ansi`` mode: a first line naming the last action (or
    empty), then the rows, the robot's tile highlighted in red.

    ``robot`` is as in :func:`lake_frame` (``False``: not marked). Without ``color`` the robot's
    tile is shown as ``@``. ``path`` replaces the tiles it leaves from with arrows (←↓→↑).
    """
    lake = _as_lake(lake)
    tiles = [list(row) for row in lake.rows]
    ncols = lake.ncols
    if path is not None:
        for s0, s1 in zip(path[:-1], path[1:], strict=True):
            r0, c0 = divmod(int(s0), ncols)
            r1, c1 = divmod(int(s1), ncols)
            step = (r1 - r0, c1 - c0)
            moves = {(0, -1): 0, (1, 0): 1, (0, 1): 2, (-1, 0): 3}
            if step in moves:
                tiles[r0][c0] = ARROWS_TEXT[moves[step]]
    where = _robot_cell(lake, robot)
    if where is not None:
        r, c = where
        tiles[r][c] = f"\x1b[41m{tiles[r][c]}\x1b[0m" if color else "@"
    head = ""
    if last_action is not None:
        head = f"  ({ACTION_NAMES[int(last_action)].capitalize()})"
    return head + "\n" + "\n".join("".join(row) for row in tiles) + "\n"


# ---------------------------------------------------------------------------- files
def save_png(array: np.ndarray, path) -> Path:
    """Write an RGB(A) ``uint8`` array as a PNG, atomically. Returns the path."""
    img = Image.fromarray(np.ascontiguousarray(array))
    return atomic_write(path, lambda tmp: img.save(tmp, format="PNG"))


def _frames_of(frames_or_env) -> list[np.ndarray]:
    """Frames from a list of arrays, or from an env: a ``rgb_array_list`` env's collected
    frames, or the current episode of a frozenlab env (drawn from its trajectory)."""
    obj = frames_or_env
    if hasattr(obj, "render_mode") and hasattr(obj, "unwrapped"):
        if obj.render_mode == "rgb_array_list":
            return list(obj.render())
        base = obj.unwrapped
        if hasattr(base, "trajectory") and getattr(base, "model", None) is not None:
            cell = getattr(base, "cell", 64)
            return [lake_frame(base.model.lake, robot=s, cell=cell) for s in base.trajectory]
        raise ValueError(
            f"frames: {type(base).__name__} keeps no frames; make it with "
            "render_mode='rgb_array_list' or pass a list of frames"
        )
    return [np.asarray(f) for f in obj]


def save_gif(frames_or_env, path, fps: float = 4) -> Path:
    """Write frames as an endlessly looping GIF at ``fps`` frames a second, atomically.

    ``frames_or_env`` is an iterable of ``(H, W, 3)`` ``uint8`` arrays, a Gymnasium env made with
    ``render_mode="rgb_array_list"`` (its collected frames), or a frozenlab env in any render
    mode (the frames of its current episode, drawn from its trajectory). Pillow stores runs of
    identical frames as one longer frame.
    """
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not fps > 0:
        raise ValueError(f"fps: expected a positive number, got {fps!r}")
    frames = _frames_of(frames_or_env)
    if not frames:
        raise ValueError("frames: nothing to write (no frames)")
    shape = frames[0].shape
    for i, f in enumerate(frames):
        if f.ndim != 3 or f.shape[2] not in (3, 4) or f.shape != shape:
            raise ValueError(f"frames: frame {i} has shape {f.shape}, expected {shape} (H, W, 3)")
    # An adaptive palette without dithering: the pictures have few colours, and dithering
    # would speckle the anti-aliased edges.
    images = [
        Image.fromarray(np.ascontiguousarray(f[..., :3], dtype=np.uint8)).convert(
            "P", palette=Image.Palette.ADAPTIVE, colors=256, dither=Image.Dither.NONE
        )
        for f in frames
    ]
    duration = max(10, round(1000 / fps))

    def write(tmp):
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=duration, loop=0)

    return atomic_write(path, write)


# ---------------------------------------------------------------------------- policies
def _policy_array(policy, n_states: int, n_actions: int) -> np.ndarray:
    pi = np.asarray(policy)
    if pi.shape != (n_states,) or not np.issubdtype(pi.dtype, np.integer):
        raise ValueError(
            f"policy: expected {n_states} integer actions (one per state), got an array of "
            f"shape {pi.shape} and type {pi.dtype}"
        )
    if pi.size and (pi.min() < 0 or pi.max() >= n_actions):
        bad = int(np.flatnonzero((pi < 0) | (pi >= n_actions))[0])
        raise ValueError(
            f"policy: state {bad} has action {int(pi[bad])}, expected 0..{n_actions - 1}"
        )
    return pi.astype(np.int64)


def _model_of(model_or_env) -> TabularModel:
    base = getattr(model_or_env, "unwrapped", model_or_env)
    model = getattr(base, "model", base)
    if isinstance(model, TabularModel):
        return model
    if isinstance(model_or_env, LakeMap | str | list | tuple):
        return TabularModel.from_lake(model_or_env)
    raise ValueError(f"model: expected a TabularModel, a frozenlab env or a lake, got "
                     f"{type(model_or_env).__name__}")


def policy_path(model, policy, max_len: int | None = None) -> list[int]:
    """The states visited following a deterministic ``policy`` from the start.

    Stops on a terminal state (goal or hole), at ``max_len`` moves (default: the number of
    states), or at the first revisit, which is included once at the end so a loop shows (a
    policy that walks into the edge stays put, so its path ends ``[..., s, s]``). On a slippery
    lake the path is the one of intended moves (the same lake without slip).

    ``model`` is a :class:`TabularModel`, a frozenlab env or a lake; ``policy`` one action per
    state.
    """
    model = _model_of(model)
    if not model.is_deterministic:
        if model.lake is None:
            raise ValueError(f"model: {model.name} is stochastic; a path needs a deterministic "
                             "model (one outcome per move)")
        model = TabularModel.from_lake(model.lake, rewards=model.rewards or "original",
                                       actions=model.actions, slip=0.0)
    pi = _policy_array(policy, model.n_states, model.n_actions)
    limit = model.n_states if max_len is None else int(max_len)
    s = model.start_state
    path, seen = [s], {s}
    for _ in range(limit):
        if model.terminal[s]:
            break
        k = int(np.argmax(model.prob[s, pi[s]]))
        s = int(model.next_state[s, pi[s], k])
        path.append(s)
        if s in seen:
            break
        seen.add(s)
    return path


def record_policy(
    model_or_env,
    policy,
    path=None,
    cell: int = 64,
    *,
    fps: float = 4,
    seed: int | None = 0,
    max_steps: int | None = None,
) -> list[np.ndarray]:
    """Frames of the robot following ``policy`` from the start; writes a GIF if ``path``.

    On a deterministic model the frames follow :func:`policy_path`; on a slippery one the
    robot's moves are sampled (reproducibly from ``seed``) until the episode ends or
    ``max_steps`` moves (default: the model's step limit).
    """
    from .model import default_max_steps

    model = _model_of(model_or_env)
    lake = _as_lake(model)
    pi = _policy_array(policy, model.n_states, model.n_actions)
    if model.is_deterministic:
        states = policy_path(model, pi, max_len=max_steps)
    else:
        rng = np.random.default_rng(seed)
        limit = default_max_steps(model.n_states) if max_steps is None else int(max_steps)
        s = int(rng.choice(model.n_states, p=model.start))
        states = [s]
        for _ in range(limit):
            a = pi[s]
            n = int(model.n_outcomes[s, a])
            k = int(rng.choice(n, p=model.prob[s, a, :n] / model.prob[s, a, :n].sum()))
            done = model.outcome[s, a, k] != CONTINUE
            s = int(model.next_state[s, a, k])
            states.append(s)
            if done:
                break
    frames = [lake_frame(lake, robot=s, cell=cell) for s in states]
    if path is not None:
        save_gif(frames, path, fps=fps)
    return frames


def path_figure(lake, policy, title: str | None = None):
    """A matplotlib ``Figure`` of the lake with the greedy path of ``policy`` as red arrows (the
    report's path figures). ``lake`` is a lake, a model or an env."""
    from matplotlib.figure import Figure

    model = _model_of(lake)
    lake_map = _as_lake(model)
    states = policy_path(model, policy)
    img = lake_frame(lake_map, robot=None, cell=64, path=states)
    side = 0.45 * max(lake_map.shape) ** 0.5 + 2.5
    fig = Figure(figsize=(side * lake_map.ncols / max(lake_map.shape),
                          side * lake_map.nrows / max(lake_map.shape) + (0.3 if title else 0)))
    ax = fig.add_subplot()
    ax.imshow(img, interpolation="lanczos")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------- window
class LakeWindow:
    """A tkinter window that draws the lake and moves the robot (the report's environment).

    Canvas items carry tags: ``"ice"``, ``"hole"``, ``"frisbee"`` and ``"robot"``. Frames are
    paced at ``fps``: :meth:`show` waits until ``1 / fps`` seconds have passed since the last
    frame before drawing a new robot position (an unchanged frame is shown at once), handling
    window events while it waits. Closing the window by hand sets :attr:`is_open` to False.
    """

    def __init__(self, lake, cell: int = 64, title: str = "frozenlab", fps: float | None = None):
        import tkinter as tk

        self.lake = _as_lake(lake)
        self.cell = _check_cell(cell)
        self.fps = fps
        try:
            self.root = tk.Tk()
        except tk.TclError as exc:
            raise RuntimeError(
                f"cannot open a window ({exc}); set DISPLAY or run under Xvfb"
            ) from None
        self.root.title(title)
        self.root.resizable(False, False)
        self.root.protocol("WM_DELETE_WINDOW", self.close)
        nrows, ncols = self.lake.shape
        cell = self.cell
        self.canvas = tk.Canvas(self.root, width=ncols * cell, height=nrows * cell,
                                highlightthickness=0, background="white")
        self.canvas.pack()
        hexa = "#{:02x}{:02x}{:02x}".format
        grid = self.lake.grid
        for r in range(nrows):
            for c in range(ncols):
                hole = grid[r, c] == "H"
                self.canvas.create_rectangle(
                    c * cell, r * cell, (c + 1) * cell, (r + 1) * cell,
                    fill=hexa(*(HOLE if hole else ICE)), outline=hexa(*GRID),
                    tags=("hole" if hole else "ice",),
                )
        gr, gc = self.lake.goal
        self.canvas.create_oval(*self._disc(gr, gc, FRISBEE_RADIUS), fill=hexa(*FRISBEE),
                                outline="", tags=("frisbee",))
        self._robot = self.canvas.create_oval(*self._disc(*self.lake.start, ROBOT_RADIUS),
                                              fill=hexa(*ROBOT), outline="", tags=("robot",))
        self.robot = self.lake.start
        self._last_frame = None  # time.monotonic() of the last new frame
        self.is_open = True
        self.root.update()

    def _disc(self, r: int, c: int, radius: float) -> tuple[float, float, float, float]:
        cx, cy, rad = (c + 0.5) * self.cell, (r + 0.5) * self.cell, radius * self.cell
        return cx - rad, cy - rad, cx + rad, cy + rad

    def robot_cell(self) -> tuple[int, int]:
        """The (row, col) the robot is drawn in, read back from the canvas."""
        x0, y0, x1, y1 = self.canvas.coords(self._robot)
        return int((y0 + y1) / 2 // self.cell), int((x0 + x1) / 2 // self.cell)

    def show(self, robot=None, title: str | None = None) -> None:
        """Draw the robot at ``robot`` (state index or (row, col); ``None``: the start)."""
        if not self.is_open:
            return
        where = _robot_cell(self.lake, robot)
        if where != self.robot and self.fps and self._last_frame is not None:
            self._wait(self._last_frame + 1.0 / self.fps)
            if not self.is_open:
                return
        if where != self.robot or self._last_frame is None:
            self._last_frame = time.monotonic()
        if where is None:
            self.canvas.itemconfigure(self._robot, state="hidden")
        else:
            self.canvas.itemconfigure(self._robot, state="normal")
            self.canvas.coords(self._robot, *self._disc(*where, ROBOT_RADIUS))
        self.robot = where
        if title is not None:
            self.root.title(title)
        self.update()

    def set_title(self, title: str) -> None:
        if self.is_open:
            self.root.title(title)
            self.update()

    def _wait(self, until: float) -> None:
        while self.is_open and (left := until - time.monotonic()) > 0:
            self.update()
            time.sleep(min(left, 0.01))

    def update(self) -> None:
        """Handle pending window events (a closed window is then noticed)."""
        if self.is_open:
            self.root.update()

    def bind(self, sequence: str, callback: Callable) -> None:
        self.root.bind(sequence, callback)

    def mainloop(self) -> None:
        if self.is_open:
            self.root.mainloop()

    def close(self) -> None:
        """Destroy the window; safe to call twice."""
        if self.is_open:
            self.is_open = False
            with contextlib.suppress(Exception):  # already gone with its display
                self.root.destroy()

    def __enter__(self) -> LakeWindow:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

