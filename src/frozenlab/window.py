"""The tkinter window: the lake drawn on a canvas in the report's look, the robot moved on it.

Used by the env's ``render_mode="human"`` and by ``frozenlab play``. tkinter is imported only
when a window is opened.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable

from .render import (
    FRISBEE,
    FRISBEE_RADIUS,
    GRID,
    HOLE,
    ICE,
    ROBOT,
    ROBOT_RADIUS,
    as_lake,
    check_cell,
    robot_cell,
)

__all__ = ["LakeWindow"]


class LakeWindow:
    """A tkinter window that draws the lake and moves the robot (the report's environment).

    Canvas items carry tags: ``"ice"``, ``"hole"``, ``"frisbee"`` and ``"robot"``. Frames are
    paced at ``fps``: :meth:`show` waits until ``1 / fps`` seconds have passed since the last
    frame before drawing a new robot position (an unchanged frame is shown at once), handling
    window events while it waits. Closing the window by hand sets :attr:`is_open` to False.
    """

    def __init__(self, lake, cell: int = 64, title: str = "frozenlab", fps: float | None = None):
        import tkinter as tk

        self.lake = as_lake(lake)
        self.cell = check_cell(cell)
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
        where = robot_cell(self.lake, robot)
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

