"""Pictures of the lake: frames as arrays, text, PNGs and GIFs.

The look is the report's: white ice with thin grey grid lines, black holes, a green circle for the
frisbee (the goal) and a red circle for the robot. Frames are drawn with numpy (circles
anti-aliased by sub-pixel coverage) and, for the red path arrows, with Pillow at four times the
size and then downsampled, so every picture is crisp at any cell size from 8 pixels up.

Nothing here knows policies: following one, and its GIFs and path figures, are
:mod:`frozenlab.rollout`; the tkinter window is :mod:`frozenlab.window`.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from ._files import atomic_write
from .maps import LakeMap
from .model import ACTION_NAMES, resolve_model

__all__ = [
    "ICE",
    "HOLE",
    "GRID",
    "FRISBEE",
    "ROBOT",
    "ARROW",
    "MIN_CELL",
    "MAX_CELL",
    "check_cell",
    "lake_frame",
    "lake_text",
    "save_gif",
    "save_png",
    "robot_frames_indexed",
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
def as_lake(lake) -> LakeMap:
    """A :class:`LakeMap` from a map, a built-in name, a file, rows, or a model or env that has
    one (see :func:`frozenlab.model.resolve_model`)."""
    if isinstance(lake, LakeMap | str | list | tuple):
        return LakeMap.resolve(lake)
    model, _ = resolve_model(lake, name="lake")
    if model.lake is None:
        raise ValueError(f"lake: {model.name} has no lake map to draw")
    return model.lake


def check_cell(cell) -> int:
    """``cell`` (pixels per tile side) as an int, or ``ValueError`` unless an integer in
    ``MIN_CELL..MAX_CELL``."""
    expected = f"expected an integer pixel size {MIN_CELL}..{MAX_CELL}"
    if isinstance(cell, bool) or not isinstance(cell, int | np.integer):
        raise ValueError(f"cell: {expected}, got {cell!r}")
    if not MIN_CELL <= int(cell) <= MAX_CELL:
        raise ValueError(f"cell: {expected}, got {cell}")
    return int(cell)


def robot_cell(lake: LakeMap, robot) -> tuple[int, int] | None:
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
    size as a coverage mask, downsampled and composited in the arrows' colour (so they are
    anti-aliased). The mask is one channel: the arrows all have one colour, and an RGBA layer
    costs four times the pixels and Pillow's premultiplied-alpha round trip on resizing."""
    k = SUPERSAMPLE
    h, w = img.shape[:2]
    layer = Image.new("L", (w * k, h * k), 0)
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
        draw.line([tuple(tail), tuple(base + u * width * 0.5)], fill=255, width=width)
        draw.polygon(
            [tuple(tip), tuple(base + normal * head * 0.55), tuple(base - normal * head * 0.55)],
            fill=255,
        )
    alpha = np.asarray(layer.resize((w, h), Image.Resampling.BOX), dtype=np.float64)[..., None]
    alpha /= 255.0
    out = img.astype(np.float64) * (1.0 - alpha) + np.asarray(ARROW, dtype=np.float64) * alpha
    return np.rint(out).astype(np.uint8)


@lru_cache(maxsize=32)
def _background_indexed(lake: LakeMap, cell: int) -> tuple[np.ndarray, np.ndarray]:
    """The background's colours (packed ``0xRRGGBB``, sorted) and each pixel's index into
    them (read-only)."""
    colours, index = np.unique(_packed(_background(lake, cell)), return_inverse=True)
    index = index.reshape(lake.nrows * cell, lake.ncols * cell)
    colours.setflags(write=False)
    index.setflags(write=False)
    return colours, index


def _packed(img: np.ndarray) -> np.ndarray:
    """RGB pixels as ``0xRRGGBB`` integers."""
    rgb = img.astype(np.uint32)
    return (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]


def robot_frames_indexed(lake, states: Sequence[int], cell: int = 64
                         ) -> tuple[np.ndarray, list[np.ndarray]] | None:
    """The frames of :func:`lake_frame` with the robot on each of ``states``, as one palette
    (``(K, 3)`` uint8, K ≤ 256) and a ``uint8`` index picture per frame, or ``None`` if they
    hold more than 256 colours. Exactly the pixels of ``lake_frame(lake, robot=s, cell=cell)``,
    computed from the background once and the robot's cell per frame, so a GIF needs no colour
    quantisation."""
    lake = as_lake(lake)
    cell = check_cell(cell)
    bg = _background(lake, cell)
    bg_colours, bg_index = _background_indexed(lake, cell)
    cells: list[tuple[int, int]] = []
    patches = []
    for s in states:
        where = robot_cell(lake, int(s))
        if where is None:  # not reached: a state index always gives a cell
            raise ValueError(f"states: {s!r} is not a state")
        r, c = where
        cells.append(where)
        patch = np.array(bg[r * cell:(r + 1) * cell, c * cell:(c + 1) * cell])
        _blend_disc(patch, 0, 0, cell, ROBOT_RADIUS, ROBOT)
        patches.append(_packed(patch))
    colours = np.union1d(bg_colours, np.concatenate([p.ravel() for p in patches])
                         if patches else bg_colours)
    if len(colours) > 256:
        return None
    palette = np.stack([(colours >> 16) & 255, (colours >> 8) & 255, colours & 255],
                       axis=1).astype(np.uint8)
    base = np.searchsorted(colours, bg_colours).astype(np.uint8)[bg_index]
    frames = []
    for (r, c), patch in zip(cells, patches, strict=True):
        frame = base.copy()
        frame[r * cell:(r + 1) * cell, c * cell:(c + 1) * cell] = np.searchsorted(colours, patch)
        frames.append(frame)
    return palette, frames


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
    lake = as_lake(lake)
    cell = check_cell(cell)
    img = np.array(_background(lake, cell))  # a writable copy
    if path is not None and len(path) > 1:
        n = lake.n_states
        bad = [s for s in path if not 0 <= int(s) < n]
        if bad:
            raise ValueError(f"path: state {bad[0]} is outside the {lake.nrows}x{lake.ncols} lake")
        img = _draw_arrows(img, lake.ncols, cell, [int(s) for s in path])
    where = robot_cell(lake, robot)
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
    lake = as_lake(lake)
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
    where = robot_cell(lake, robot)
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
