"""The report's pictures drawn with Pillow (the value functions): colours, arrows, holes and the
colour bar's ticks, checked against hand-made values."""

from __future__ import annotations

import numpy as np

from frozenlab import LakeMap
from frozenlab.report import figures

LAKE = LakeMap.builtin("4x4")  # SFFF / FHFH / FFFH / HFFG
HOLES = [5, 7, 11, 12]
YELLOW, PURPLE = (253, 231, 37), (68, 1, 84)  # viridis at 1 and at 0


def test_value_figure_paints_the_scale_the_holes_and_the_greedy_arrows():
    values = np.arange(16, dtype=float)  # state s has value s: 14 is the largest live one
    policy = np.full(16, 2)  # right everywhere
    policy[0] = 0  # left at the start
    picture = figures.value_figure(LAKE, {"a": (values, policy)}, "t", dpi=60)
    pixels = np.asarray(picture).astype(int)
    nrows = ncols = 4
    side = 3.4
    cell = round((side - 0.2) * 60) // 4
    top = picture.height - round(0.2 * 60) - cell * nrows
    column = picture.width - round(1.15 * 60) - round(0.2 * 60)
    left = round(0.2 * 60 + 0.5 * column - cell * ncols / 2)

    def corner(s):  # a pixel near the cell's corner, away from its arrow
        r, c = divmod(s, ncols)
        return tuple(pixels[top + r * cell + 2, left + c * cell + 2])

    assert corner(14) == YELLOW and corner(0) == PURPLE
    for s in HOLES:
        assert corner(s) == (0, 0, 0)
    # the arrows: on state 0 (dark, so white) pointing left, its head (the wide end) on the left
    for s, head_left in ((0, True), (1, False), (2, False)):
        r, c = divmod(s, ncols)
        patch = pixels[top + r * cell:top + (r + 1) * cell, left + c * cell:left + (c + 1) * cell]
        background = np.array(corner(s))
        drawn = np.abs(patch - background).sum(axis=2) > 60
        rows_per_column = drawn.sum(axis=0)
        half = cell // 2
        wide_left = rows_per_column[:half].max() > rows_per_column[half:].max()
        assert drawn.any() and wide_left == head_left, s
    # no arrow on a hole: its cell is black inside its grid lines
    r, c = divmod(5, ncols)
    assert (pixels[top + r * cell + 1:top + (r + 1) * cell - 1,
                   left + c * cell + 1:left + (c + 1) * cell - 1] == 0).all()


def test_colour_bar_ticks_are_round_and_written_alike():
    assert figures.colour_bar_ticks(3.0, 10.0) == [(float(v), str(v)) for v in range(3, 11)]
    ticks = figures.colour_bar_ticks(-1.0, 1.0)
    assert [t for t, _ in ticks] == [-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0]
    assert [label for _, label in ticks][:2] == ["\u22121.00", "\u22120.75"]
    assert ticks[4][1] == "0.00" and ticks[-1][1] == "1.00"


def test_render_job_encodes_the_value_figure_as_png():
    import io

    from PIL import Image

    data = figures.render_job("values", {"lake": LAKE, "panels": {
        "a": (np.zeros(16), np.zeros(16, dtype=int))}, "title": "t"}, dpi=40)[0]
    with Image.open(io.BytesIO(data)) as img:
        assert img.format == "PNG" and img.mode == "RGB"


def test_save_figure_writes_a_pillow_picture_as_png(tmp_path):
    from PIL import Image

    picture = figures.paths_figure(LAKE, {"a": [0, 4]}, "t", dpi=40)
    data = figures.save_figure(picture, tmp_path / "p.png")
    with Image.open(tmp_path / "p.png") as img:
        assert img.size == picture.size and (tmp_path / "p.png").read_bytes() == data


def test_figure_png_holds_the_drawn_pixels_as_rgb():
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    fig = figures.episodes_distribution_figure(
        [("sarsa", "original", np.array([3.0, 5.0]), 2)], "t")
    data = figures.figure_png(fig, dpi=40)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    drawn = np.asarray(canvas.buffer_rgba())
    with Image.open(io.BytesIO(data)) as img:
        assert img.format == "PNG" and img.mode == "RGB"
        np.testing.assert_array_equal(np.asarray(img), drawn[..., :3])


def test_episodes_figure_boxes_colours_and_labels_inside():
    """One box per group that has values, at its place, in its algorithm's colour; episode
    counts with thousands separators (no mathtext on a log scale either); every label, the
    longest tick label and the axis label included, inside the picture."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import to_hex

    rng = np.random.default_rng(1)
    linear = [("mc", "original", 90_000 + rng.integers(0, 9_000, 5), 20),
              ("mc", "valid", np.array([np.nan]), 20),  # no seed found one: no box
              ("sarsa", "original", 15_000 + rng.integers(0, 4_000, 20), 20),
              ("q_learning", "original", 4_000 + rng.integers(0, 4_000, 20), 20)]
    log = [("mc", "original", np.array([900.0, 2_000.0, 2_500.0]), 3),
           ("q_learning", "reshaped", np.array([30.0, 80.0, 150.0]), 3)]
    for groups, scale in ((linear, "linear"), (log, "log")):
        fig = figures.episodes_distribution_figure(groups, "t")
        FigureCanvasAgg(fig).draw()
        (ax,) = fig.axes
        assert ax.get_yscale() == scale
        medians = [line for line in ax.lines if to_hex(line.get_color()) == "#000000"]
        with_values = [i + 1 for i, g in enumerate(groups) if np.isfinite(g[2]).any()]
        assert sorted(float(np.mean(m.get_xdata())) for m in medians) == with_values
        outlines = [line for line in ax.lines  # a box: a closed line of 5 points
                    if line.get_linestyle() != "None" and len(line.get_xdata()) == 5]
        boxes = {float(np.ptp(line.get_xdata()) / 2 + np.min(line.get_xdata())):
                 to_hex(line.get_color()) for line in outlines}
        assert boxes == {float(i): figures.COLOURS[groups[i - 1][0]] for i in with_values}
        low, high = ax.get_ylim()
        shown = [t for t in ax.get_yticklabels()
                 if t.get_text() and low <= t.get_position()[1] <= high]
        assert shown and all("$" not in t.get_text() for t in shown)
        if scale == "linear":
            assert "100,000" in {t.get_text() for t in shown}
        picture = fig.bbox
        for text in [*shown, ax.yaxis.label, ax.title, *ax.get_xticklabels()]:
            box = text.get_window_extent()
            assert picture.x0 <= box.x0 and box.x1 <= picture.x1, text.get_text()
            assert picture.y0 <= box.y0 and box.y1 <= picture.y1, text.get_text()
