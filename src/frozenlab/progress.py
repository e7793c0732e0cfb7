"""How far a long piece of work has got, on stderr: a Rich progress bar on a terminal, plain
lines elsewhere (a log file, a pipe), nothing when asked for quiet.

:class:`Progress` is told the work done so far (``update``, ``advance``) and decides what to show:

- ``"bar"``: a Rich bar (done out of the total, the rate, the time elapsed and left), started
  once the work has run ``bar_after`` seconds, so that a short run shows none (transient ones
  disappear when closed);
- ``"lines"``: one plain line when the work crosses another tenth of the total, or when
  :data:`LINE_SECONDS` (30 s) have passed since the last line, whichever comes first, but none
  in the first ``lines_after`` seconds (a short run writes nothing), e.g.
  ``frozenlab run: 1200/8352 runs (14%), 41 s, about 4 min left``;
- ``"off"``: nothing;
- ``"auto"``: ``"bar"`` if the stream is a terminal, else ``"lines"``.

The clock starts at the first update (the work's start: ``train()`` reports 0 episodes done
when it starts learning), and is a parameter, so the schedule of the lines is tested without
waiting. The package
imports nothing here but the standard library; Rich comes with the first bar.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "MODES", "LINE_SECONDS", "LINE_SHARE", "duration_text", "progress_line"]

MODES = ("auto", "bar", "lines", "off")
#: A plain line at least this often (seconds) while the work goes on ...
LINE_SECONDS = 30.0
#: ... and at each of these shares of the total crossed.
LINE_SHARE = 0.1


def duration_text(seconds: float) -> str:
    """``41 s``, ``4 min``, ``1 h 5 min``: a duration rounded for a progress line."""
    seconds = max(0.0, float(seconds))
    if seconds < 100:
        return f"{seconds:.0f} s"
    minutes = round(seconds / 60)
    if minutes < 60:
        return f"{minutes} min"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes} min" if minutes else f"{hours} h"


def progress_line(label: str, done: int, total: int, unit: str, elapsed: float,
                  left: float | None) -> str:
    """One plain progress line: ``label: done/total unit (share), elapsed, about left``."""
    share = done / total if total > 0 else 1.0
    text = (f"{label}: {done:,}/{total:,} {unit} ({100 * share:.0f}%), "
            f"{duration_text(elapsed)}")
    if left is not None and done < total:
        text += f", about {duration_text(left)} left"
    return text


class Progress:
    """The progress of ``total`` units of work (``unit``: "runs", "episodes") on ``stream``
    (default: stderr), shown as ``mode`` says (:data:`MODES`). ``done`` units were done before
    (a resumed study): the time left is estimated from the rate of the units done since.

    A context manager: leaving it (also by an exception, such as Ctrl-C's
    ``KeyboardInterrupt``) stops the bar, so the terminal is left as it was."""

    def __init__(self, label: str, total: int, unit: str, *, done: int = 0,
                 mode: str = "auto", stream: TextIO | None = None, bar_after: float = 1.0,
                 lines_after: float = 2.0, rate: bool = False, transient: bool = False,
                 clock: Callable[[], float] = time.monotonic):
        if mode not in MODES:
            raise ValueError(f"progress mode: expected one of {', '.join(MODES)}, got {mode!r}")
        self.label, self.unit = label, unit
        self.total = max(0, int(total))
        self.done = self.start_done = int(done)
        self.stream = sys.stderr if stream is None else stream
        if mode == "auto":
            isatty = getattr(self.stream, "isatty", None)
            mode = "bar" if isatty is not None and isatty() else "lines"
        self.mode = mode
        self.bar_after, self.lines_after = bar_after, lines_after
        self.rate, self.transient = rate, transient
        self.clock = clock
        self.t0: float | None = None  # the clock starts at the first update
        self.lines: list[str] = []  # the plain lines written
        self._last_mark = self._share_mark(self.done)  # the tenth of the last line (or start)
        self._last_time = 0.0  # when the last line was written (or the start), from t0
        self._bar = None
        self._task = None

    # ----------------------------------------------------------------- the work
    def update(self, done: int, total: int | None = None) -> None:
        """The work done so far is ``done`` units (of ``total``, if it changed). The first
        update starts the clock: the units done then count as done before."""
        if self.t0 is None:
            self.t0 = self.clock()
            self.start_done = int(done)
            self._last_mark = self._share_mark(int(done))
        if total is not None:
            self.total = max(0, int(total))
        self.done = int(done)
        self._show()

    def advance(self, units: int) -> None:
        """``units`` more units are done."""
        self.update(self.done + int(units))

    def __call__(self, done: int, total: int | None = None) -> None:
        """The same as :meth:`update`: a Progress is a ``progress`` callback of ``train()``."""
        self.update(done, total)

    def close(self) -> None:
        """Stop the bar (a transient one disappears); the lines stay written."""
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ----------------------------------------------------------------- what is shown
    def elapsed(self) -> float:
        """Seconds since the first update (0 before it)."""
        return 0.0 if self.t0 is None else self.clock() - self.t0

    def seconds_left(self) -> float | None:
        """The time left at the rate of the units done since the start, or None before any."""
        new = self.done - self.start_done
        if new <= 0:
            return None
        return self.elapsed() / new * max(0, self.total - self.done)

    def _share_mark(self, done: int) -> int:
        """The number of whole :data:`LINE_SHARE` steps of the total that ``done`` reached."""
        if self.total <= 0:
            return 0
        return int(done / self.total / LINE_SHARE + 1e-9)

    def _show(self) -> None:
        if self.mode == "bar":
            if self._bar is None and self.elapsed() >= self.bar_after and \
                    self.done < self.total:
                self._start_bar()
            if self._bar is not None:
                self._update_bar()
        elif self.mode == "lines":
            self._maybe_line()

    def _maybe_line(self) -> None:
        """A line when another tenth of the total is reached or :data:`LINE_SECONDS` have
        passed since the last line, once the work has run ``lines_after`` seconds."""
        now = self.elapsed()
        if now < self.lines_after:
            return
        mark = self._share_mark(self.done)
        if mark <= self._last_mark and now - self._last_time < LINE_SECONDS:
            return
        self._last_mark, self._last_time = max(mark, self._last_mark), now
        line = progress_line(self.label, self.done, self.total, self.unit, now,
                             self.seconds_left())
        self.lines.append(line)
        print(line, file=self.stream, flush=True)

    def _start_bar(self) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
        from rich.progress import Progress as RichProgress

        columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                   TextColumn(f"{self.unit},")]
        if self.rate:
            columns.append(TextColumn("{task.fields[rate]}"))
        columns += [TimeElapsedColumn(), TextColumn("elapsed,"), TimeRemainingColumn(),
                    TextColumn("left")]
        self._bar = RichProgress(*columns, console=Console(file=self.stream),
                                 transient=self.transient)
        self._task = self._bar.add_task(self.label, total=max(1, self.total),
                                        completed=self.done, rate="")
        self._bar.start()

    def _update_bar(self) -> None:
        assert self._bar is not None and self._task is not None
        rate = ""
        new, elapsed = self.done - self.start_done, self.elapsed()
        if self.rate and elapsed > 0:
            rate = f"{new / elapsed:,.0f} {self.unit}/s,"
        self._bar.update(self._task, completed=self.done, total=max(1, self.total), rate=rate)
