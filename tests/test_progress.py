"""Progress on stderr (``frozenlab.progress.Progress``): plain lines where stderr is no terminal,
at each tenth of the work or every 30 s, none in the first 2 s; a Rich bar on a terminal; none
with ``-q``. The schedule is tested on a clock the test turns; the commands in subprocesses
whose stderr is a pipe (and, for the bar, a pseudo-terminal)."""

from __future__ import annotations

import io
import os
import re
import subprocess
import textwrap

import pytest

from frozenlab.progress import LINE_SECONDS, Progress, duration_text, progress_line
from helpers import frozenlab_cmd, write_study

LINE = re.compile(r"^(frozenlab \w+): ([\d,]+)/([\d,]+) (\w+) \((\d+)%\), (\d+ s|\d+ min|\d+ h"
                  r"(?: \d+ min)?)(?:, about (?:\d+ s|\d+ min|\d+ h(?: \d+ min)?) left)?$")


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _lines(**kwargs) -> tuple[Progress, io.StringIO, Clock]:
    stream, clock = io.StringIO(), Clock()
    return Progress("frozenlab run", 1000, "runs", mode="lines", stream=stream, clock=clock,
                    **kwargs), stream, clock


def test_nothing_in_the_first_two_seconds_then_a_line_at_each_tenth():
    p, stream, clock = _lines()
    p.update(0)  # the work starts
    for done, now in ((50, 0.5), (150, 1.0), (350, 1.9)):
        clock.now = 100 + now
        p.update(done)
    assert stream.getvalue() == ""  # a run that ends within 2 s writes nothing
    clock.now = 102.0
    p.update(360)  # past the quiet start: the tenths passed meanwhile give one line
    clock.now = 102.5
    p.update(390)  # still in the same tenth: no line
    clock.now = 104.0
    p.update(420)
    clock.now = 110.0
    p.update(1000)
    assert stream.getvalue().splitlines() == [
        "frozenlab run: 360/1,000 runs (36%), 2 s, about 4 s left",
        "frozenlab run: 420/1,000 runs (42%), 4 s, about 6 s left",
        "frozenlab run: 1,000/1,000 runs (100%), 10 s",
    ] == p.lines
    assert all(LINE.match(line) for line in p.lines)


def test_a_line_every_thirty_seconds_when_the_tenths_come_slowly():
    p, stream, clock = _lines()
    p.update(0)
    times = []
    for step in range(1, 200):
        clock.now = 100 + step * 1.0
        p.update(step // 4)  # 0.4% a second: a tenth in 250 s
        if len(p.lines) > len(times):
            times.append(clock.now - 100)
    assert times[:3] == [LINE_SECONDS, 2 * LINE_SECONDS, 3 * LINE_SECONDS]
    # 7 runs in 30 s, 993 left: 4256 s
    assert p.lines[0] == "frozenlab run: 7/1,000 runs (1%), 30 s, about 1 h 11 min left"


def test_time_left_counts_only_the_work_done_since_the_start():
    p, stream, clock = _lines(done=500)  # a resumed study: 500 runs found done
    p.update(500)
    clock.now = 110.0
    p.update(600)  # 100 runs in 10 s, 400 left: 40 s
    assert p.lines == ["frozenlab run: 600/1,000 runs (60%), 10 s, about 40 s left"]


def test_off_writes_nothing_and_auto_follows_the_stream():
    stream = io.StringIO()
    quiet = Progress("x", 10, "runs", mode="off", stream=stream)
    quiet.update(0)
    quiet.update(10)
    assert stream.getvalue() == "" and quiet.lines == []
    assert Progress("x", 10, "runs", stream=io.StringIO()).mode == "lines"

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    assert Progress("x", 10, "runs", stream=Terminal()).mode == "bar"
    with pytest.raises(ValueError, match="^progress mode: expected one of auto, bar, lines, "
                                         "off, got 'loud'$"):
        Progress("x", 10, "runs", mode="loud")


def test_the_bar_waits_for_the_run_to_last():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    stream, clock = Terminal(), Clock()
    with Progress("frozenlab train", 100, "episodes", stream=stream, clock=clock,
                  bar_after=1.0) as p:
        p.update(0)
        clock.now += 0.5
        p.update(40)
        assert p._bar is None and stream.getvalue() == ""
        clock.now += 0.6
        p.update(60)
        assert p._bar is not None
    assert p._bar is None  # stopped on leaving
    assert "60/100" in stream.getvalue() and "episodes" in stream.getvalue()


def test_durations_read_as_a_person_would_say_them():
    assert [duration_text(s) for s in (0, 41.4, 99, 100, 240, 3599, 3600, 3900, 7200)] == \
        ["0 s", "41 s", "99 s", "2 min", "4 min", "1 h", "1 h", "1 h 5 min", "2 h"]
    assert progress_line("frozenlab run", 1200, 8352, "runs", 41, 240) == \
        "frozenlab run: 1,200/8,352 runs (14%), 41 s, about 4 min left"


# --------------------------------------------------------------------------- the commands
STUDY = """
    name = "progress"
    seeds = 8
    algorithms = ["mc"]
    [[lakes]]
    map = "10x10"
    episodes = 300000
"""


@pytest.mark.slow
def test_frozenlab_run_writes_lines_into_a_pipe_and_none_with_quiet(tmp_path):
    """8 runs of Monte Carlo on 10x10, 300,000 episodes each, on one worker: about a second a
    run on an idle core, one run a batch, so a line at each of several eighths after the first
    2 s; the first arrives while the study still runs (issue 19, found 6: nothing came before
    the end)."""
    path = write_study(tmp_path, textwrap.dedent(STUDY))
    env = {**os.environ, "COLUMNS": "100"}
    proc = subprocess.Popen(frozenlab_cmd("run", str(path), "--out", str(tmp_path / "a"),
                                          "--workers", "1"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stderr is not None
    first = proc.stderr.readline()
    running = proc.poll() is None
    stdout, rest = proc.communicate(timeout=600)
    done = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, first + rest)
    assert done.returncode == 0, done.stderr
    assert running and LINE.match(first.rstrip("\n")), first
    lines = done.stderr.splitlines()
    assert lines, "no progress line"
    parsed = [LINE.match(line) for line in lines]
    assert all(parsed), lines
    assert {m.group(1) for m in parsed} == {"frozenlab run"}
    counts = [int(m.group(2).replace(",", "")) for m in parsed]
    assert counts == sorted(counts) and counts[-1] == 8 and {m.group(3) for m in parsed} == {"8"}
    assert len(lines) >= 2 and "8 runs of study 'progress'" in done.stdout
    quiet = subprocess.run(frozenlab_cmd("run", str(path), "--out", str(tmp_path / "b"),
                                         "--workers", "1", "-q"),
                           capture_output=True, text=True, timeout=600, env=env)
    assert quiet.returncode == 0 and quiet.stderr == "" and quiet.stdout == ""
