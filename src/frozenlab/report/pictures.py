"""The report's pictures of the lake, painted with Pillow (no axes to lay out): the final greedy
paths side by side (:func:`paths_figure`), the value functions as heatmaps with the greedy
actions as arrows (:func:`value_figure`), and the robot following a policy as a GIF
(:func:`policy_gif`, :func:`path_gif`). The lake's look (black holes, a green frisbee, a red
robot, red arrows) comes from :mod:`frozenlab.render`, paths from
:func:`frozenlab.rollout.policy_path`; labels are in matplotlib's DejaVu Sans."""

from __future__ import annotations

import io

import numpy as np

from .. import render
from ..rollout import policy_path
from .style import DPI

__all__ = ["paths_layout", "paths_figure", "colour_bar_ticks", "value_figure", "policy_gif",
           "path_gif"]


def _path_note(lake, path) -> str:
    end = path[-1]
    r, c = divmod(end, lake.ncols)
    tile = lake.grid[r, c]
    moves = len(path) - 1
    steps = f"{moves} step{'' if moves == 1 else 's'}"
    if tile == "G":
        return f"{steps} to the goal"
    if tile == "H":
        return f"falls into a hole after {steps}"
    if len(path) >= 2 and path[-1] == path[-2]:
        return f"stuck against the edge after {steps}"
    return f"goes round in a loop after {steps}"


def paths_layout(lake, n: int, dpi: int = DPI) -> tuple[tuple[int, int], list[tuple]]:
    """The pixel layout of :func:`paths_figure` with ``n`` panels: the picture's (width,
    height) and each panel's lake box (left, top, right, bottom). A panel is 3.2 inches wide
    (4 for lakes wider or taller than 8 cells) with the lake as large as fits under its
    label, 0.95 inch above for the title and labels."""
    side = 3.2 if max(lake.shape) <= 8 else 4.0
    n = max(1, n)
    column, width, height = round(side * dpi), round(side * n * dpi), round((side + 0.9) * dpi)
    room = round((side - 0.2) * dpi)  # the lake's box: its longer side fills it
    nrows, ncols = lake.shape
    w, h = (room, max(1, round(room * nrows / ncols))) if ncols >= nrows else \
        (max(1, round(room * ncols / nrows)), room)
    bottom = height - round(0.15 * dpi)
    boxes = []
    for i in range(n):
        left = i * column + (column - w) // 2
        boxes.append((left, bottom - h, left + w, bottom))
    return (width, height), boxes


def _font(size: int, bold: bool = False):
    """matplotlib's DejaVu Sans (bold: DejaVu Sans Bold) at ``size`` pixels, for pictures
    drawn with Pillow (the font of the other figures)."""
    from pathlib import Path

    import matplotlib
    from PIL import ImageFont

    name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
    return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / name),
                              size)


def paths_figure(lake, paths: dict[str, list[int]], title: str, dpi: int = DPI):
    """Each labelled path (states from the start) as red arrows on its own copy of the lake,
    side by side, under ``title``: a Pillow image (RGB) laid out by :func:`paths_layout`.

    The lakes are :func:`frozenlab.render.lake_frame`'s pictures (40 pixels a cell up to 8
    cells a side, else 24) scaled to their boxes, each framed in black under its label and
    what its path does. Drawn with Pillow, not matplotlib: the picture has no axes to measure
    or lay out, and draws in about a fifth of the time."""
    from PIL import Image, ImageDraw

    (width, height), boxes = paths_layout(lake, len(paths), dpi)
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    cell = 40 if max(lake.shape) <= 8 else 24
    small, large = _font(round(9 * dpi / 72)), _font(round(11 * dpi / 72))
    for (left, top, right, bottom), (label, path) in zip(boxes, paths.items(), strict=False):
        frame = Image.fromarray(render.lake_frame(lake, robot=None, cell=cell, path=path))
        image.paste(frame.resize((right - left, bottom - top), Image.Resampling.LANCZOS),
                    (left, top))
        draw.rectangle((left - 1, top - 1, right, bottom), outline="black")
        draw.multiline_text(((left + right) / 2, top - round(0.06 * dpi)),
                            f"{label}\n{_path_note(lake, path)}", fill="black", font=small,
                            anchor="md", align="center", spacing=round(2 * dpi / 72))
    draw.text((width / 2, round(0.08 * dpi)), title, fill="black", font=large, anchor="ma")
    return image


def _value_range(lake, panels) -> tuple[float, float]:
    """The colour scale of :func:`value_figure`: the finite values of every panel's
    non-terminal states (a half unit either side of a single value)."""
    terminal = np.isin(lake.grid, ["H", "G"]).ravel()
    live = [np.asarray(v, dtype=float)[~terminal] for v, _ in panels.values()]
    stacked = np.concatenate([x[np.isfinite(x)] for x in live]) if live else np.array([0.0])
    vmin, vmax = (float(stacked.min()), float(stacked.max())) if stacked.size else (0.0, 1.0)
    if vmin == vmax:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    return vmin, vmax


def colour_bar_ticks(vmin: float, vmax: float) -> list[tuple[float, str]]:
    """Round tick values within [vmin, vmax] (matplotlib's ``MaxNLocator``, steps of 1, 2,
    2.5 or 5) with labels of one number of decimals, minus signs as matplotlib writes them."""
    from matplotlib.ticker import MaxNLocator

    span = vmax - vmin
    values = [float(t) for t in MaxNLocator(nbins=8, steps=[1, 2, 2.5, 5, 10]).tick_values(
        vmin, vmax) if vmin - 1e-9 * span <= t <= vmax + 1e-9 * span]
    decimals = next((d for d in range(7) if all(abs(round(t, d) - t) <= 1e-9 * max(span, 1e-300)
                                                 for t in values)), 6)
    return [(t, f"{0.0 if abs(t) <= 1e-12 * span else t:.{decimals}f}".replace("-", "\u2212"))
            for t in values]


def _arrow_sprite(action: int, size: int, colour: tuple) -> tuple:
    """An anti-aliased arrow of ``size`` pixels pointing along ``action`` (left, down, right,
    up) in ``colour``: (colour image, coverage mask), drawn at 4x and reduced."""
    from PIL import Image, ImageDraw

    k = 4
    shaft, head, neck = 0.07, 0.24, 0.05
    outline = np.array([(-0.5, -shaft), (neck, -shaft), (neck, -head), (0.5, 0.0),
                        (neck, head), (neck, shaft), (-0.5, shaft)])
    dx, dy = ((-1, 0), (0, 1), (1, 0), (0, -1))[action]  # on the picture, y grows down
    turned = outline @ np.array([[dx, -dy], [dy, dx]]).T
    mask = Image.new("L", (size * k, size * k), 0)
    ImageDraw.Draw(mask).polygon([tuple(p) for p in (turned + 0.5) * size * k], fill=255)
    return Image.new("RGB", (size, size), colour), mask.resize((size, size),
                                                              Image.Resampling.BOX)


def value_figure(lake, panels: dict[str, tuple[np.ndarray, np.ndarray]], title: str,
                 dpi: int = DPI):
    """Heatmaps of state values with the policy's action in each non-terminal state as an
    arrow (white on dark cells, black on light ones); ``panels[label] = (values (S,),
    policy (S,))``. Holes are black, the goal is marked G; all panels share one colour scale
    (viridis, with a colour bar). A Pillow image (RGB): a heatmap is a picture of cells, so it
    is painted cell by cell, not laid out by matplotlib."""
    import matplotlib as mpl
    from PIL import Image, ImageDraw

    nrows, ncols = lake.shape
    grid = lake.grid
    vmin, vmax = _value_range(lake, panels)
    n = max(1, len(panels))
    side = 3.4 if max(lake.shape) <= 8 else 4.4
    width, height = round((side * n + 1.0) * dpi), round((side + 0.8) * dpi)
    cell = round((side - 0.2) * dpi) // max(nrows, ncols)
    w, h = cell * ncols, cell * nrows
    top = height - round(0.2 * dpi) - h
    column = (width - round(1.15 * dpi) - round(0.2 * dpi)) / n
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    small, large = _font(round(9 * dpi / 72)), _font(round(11 * dpi / 72))
    ticks_font = _font(round(10 * dpi / 72))
    viridis = mpl.colormaps["viridis"]
    font = 11 if max(lake.shape) <= 8 else 8
    bold = _font(round(font * dpi / 72), bold=True)
    arrow = max(3, round(0.9 * font * dpi / 72))
    holes = (grid == "H").ravel()
    sprites: dict[tuple, tuple] = {}  # (action, colour): this picture's arrows, drawn once
    goal_r, goal_c = lake.goal
    live = [s for s in range(nrows * ncols) if grid[divmod(s, ncols)] not in ("H", "G")]
    for i, (label, (values, policy)) in enumerate(panels.items()):
        left = round(0.2 * dpi + (i + 0.5) * column - w / 2)
        v = np.asarray(values, dtype=float)
        shade = np.clip(np.nan_to_num((v - vmin) / (vmax - vmin), nan=0.0), 0.0, 1.0)
        colours = (viridis(shade)[:, :3] * 255).round().astype(np.uint8)
        colours[holes | ~np.isfinite(v)] = 0
        cells = colours.reshape(nrows, ncols, 3)
        picture = np.repeat(np.repeat(cells, cell, axis=0), cell, axis=1)
        image.paste(Image.fromarray(picture), (left, top))
        for s in live:  # the greedy actions
            r, c = divmod(s, ncols)
            colour = (0, 0, 0) if shade[s] > 0.6 else (255, 255, 255)
            key = (int(policy[s]), colour)
            if key not in sprites:
                sprites[key] = _arrow_sprite(key[0], arrow, colour)
            fill, mask = sprites[key]
            image.paste(fill, (left + c * cell + (cell - arrow) // 2,
                               top + r * cell + (cell - arrow) // 2), mask)
        draw.text((left + goal_c * cell + cell / 2, top + goal_r * cell + cell / 2), "G",
                  fill="white", font=bold, anchor="mm")
        draw.rectangle((left - 1, top - 1, left + w, top + h), outline="black")
        draw.text((left + w / 2, top - round(0.06 * dpi)), label, fill="black", font=small,
                  anchor="md")
    # the colour bar: the scale from vmin (bottom) to vmax, its ticks and its label
    bar_left, bar_w = width - round(0.95 * dpi), round(0.14 * dpi)
    ramp = (viridis(np.linspace(1.0, 0.0, h))[:, :3] * 255).round().astype(np.uint8)
    image.paste(Image.fromarray(np.repeat(ramp[:, None], bar_w, axis=1)), (bar_left, top))
    draw.rectangle((bar_left - 1, top - 1, bar_left + bar_w, top + h), outline="black")
    tick = round(3.5 * dpi / 72)
    widest = 0.0
    for value, text in colour_bar_ticks(vmin, vmax):
        y = top + (h - 1) * (vmax - value) / (vmax - vmin)
        draw.line((bar_left + bar_w, y, bar_left + bar_w + tick, y), fill="black")
        draw.text((bar_left + bar_w + tick + 3, y), text, fill="black", font=ticks_font,
                  anchor="lm")
        widest = max(widest, draw.textlength(text, font=ticks_font))
    name = Image.new("L", (round(draw.textlength("state value", font=ticks_font)) + 4,
                           round(14 * dpi / 72)), 255)
    ImageDraw.Draw(name).text((2, name.height / 2), "state value", fill=0, font=ticks_font,
                              anchor="lm")
    name = name.rotate(90, expand=True)
    image.paste(name.convert("RGB"), (round(bar_left + bar_w + tick + 8 + widest),
                                      round(top + (h - name.height) / 2)))
    draw.text((width / 2, round(0.08 * dpi)), title, fill="black", font=large, anchor="ma")
    return image


def policy_gif(model, policy, cell: int = 32, fps: float = 4) -> bytes:
    """The robot following ``policy`` from the start (the states of :func:`policy_path`) as GIF
    bytes, one frame per state; the last frame is held three times as long."""
    return path_gif(model.lake, policy_path(model, policy), cell=cell, fps=fps)


def path_gif(lake, states, cell: int = 32, fps: float = 4) -> bytes:
    """The robot visiting ``states`` in turn on ``lake`` as GIF bytes (see :func:`policy_gif`):
    the frames of :func:`frozenlab.render.lake_frame`, on one exact palette."""
    from PIL import Image

    indexed = render.robot_frames_indexed(lake, states, cell=cell)
    if indexed is not None:
        palette, pictures = indexed
        flat = palette.ravel().tolist()
        images = []
        for picture in pictures:
            image = Image.fromarray(picture)  # "L", which putpalette makes "P"
            image.putpalette(flat)
            images.append(image)
    else:  # more colours than a GIF palette holds: quantise each frame
        images = [Image.fromarray(render.lake_frame(lake, robot=s, cell=cell)).convert(
            "P", palette=Image.Palette.ADAPTIVE, colors=256, dither=Image.Dither.NONE)
            for s in states]
    step = max(10, round(1000 / fps))
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=[step] * (len(images) - 1) + [3 * step], loop=0)
    return buffer.getvalue()
