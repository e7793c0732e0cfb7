"""report.html in a real browser: headless Chromium loads the page, an inline script counts the
images that decoded (``complete && naturalWidth > 0``) and the tables wider than their box (that
scroll sideways) into ``document.body.dataset``, and the dumped DOM must show every image loaded
and, in a 1400-pixel-wide window, no table scrolling sideways.

Skips when Chromium is missing, unless ``$CI`` is set (then the missing browser is a failure).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

import frozenlab
from frozenlab.report import MemorySource, make_report
from frozenlab.report.best import best_settings
from frozenlab.report.html import render_html
from frozenlab.report.reference import ALGORITHMS, ENVIRONMENTS, LAKES
from frozenlab.report.table_data import build_tables

pytestmark = pytest.mark.browser

VARIANTS = {"original": {"rewards": "original", "actions": "all"},
            "reshaped": {"rewards": "reshaped", "actions": "all"},
            "valid": {"rewards": "original", "actions": "valid"}}


def _chromium() -> str:
    for name in ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome"):
        exe = shutil.which(name)
        if exe:
            return exe
    reason = "headless Chromium not found (Debian: apt-get install chromium)"
    if os.environ.get("CI"):
        pytest.fail(f"{reason}; CI is set, so the browser test must run")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def report_html(tmp_path_factory):
    source = MemorySource()
    for algorithm in ("mc", "sarsa", "q_learning"):
        for env, kwargs in VARIANTS.items():
            for seed in (0, 1):
                result = frozenlab.train(algorithm, "4x4", episodes=200, seed=seed, **kwargs)
                source.add(result, lake="4x4", environment=env)
    out = tmp_path_factory.mktemp("browser") / "report"
    built = make_report(out.parent, out, source=source, dpi=50)
    return built


def _dump_dom(exe: str, page, profile, width: int = 1400) -> str:
    """The DOM of ``page`` after its load scripts ran, in a ``width``-pixel-wide window."""
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--disable-dev-shm-usage", f"--user-data-dir={profile}",
           f"--window-size={width},1000", "--virtual-time-budget=10000", "--dump-dom",
           page.resolve().as_uri()]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    except subprocess.TimeoutExpired:
        pytest.fail("chromium did not finish within 90 s")
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def _count(dom: str, name: str) -> int:
    found = re.search(rf'data-{name}="(\d+)"', dom)
    assert found, f"the page's load script did not set data-{name}"
    return int(found.group(1))


def test_every_image_loads_in_chromium(report_html, tmp_path):
    exe = _chromium()
    html = report_html.html
    expected = len(report_html.figures) + len(report_html.gifs)
    assert expected == len(re.findall(r"<img ", html.read_text()))
    dom = _dump_dom(exe, html, tmp_path / "profile")
    assert _count(dom, "images-total") == expected
    assert _count(dom, "images-ok") == expected
    # Tables 1, 3, 5 (the report's layout, the readings, extras) and one table per section
    sections = sum(sum(not isinstance(b, str) for b in s.blocks)
                   for s in report_html.sections)
    assert sections > 0
    assert _count(dom, "tables-total") == 3 * 3 + sections
    assert _count(dom, "tables-wide") == 0


def wide_results(seeds: int = 20) -> pd.DataFrame:
    """Results whose cells print as wide as the built-in study's widest (five-digit episode
    numbers with intervals, k/n seeds), on every row of Tables 1-6 and a seventh table, with
    two settings each (long grid labels)."""
    gen = np.random.default_rng(0)
    settings = ("alpha=0.1,epsilon=0.1,gamma=0.99,episodes=100000",
                "alpha=0.05,epsilon.kind=linear,epsilon.start=1.0,gamma=0.999")
    rows = []
    for algorithm in (*ALGORITHMS, "double_q"):
        for lake in LAKES:
            for env in ENVIRONMENTS:
                for setting in settings:
                    for seed in range(seeds):
                        found = bool(gen.random() < 0.6)
                        episodes = float(gen.integers(10_000, 99_999)) if found else None
                        rows.append({
                            "run_id": f"{algorithm}-{lake}-{env}-{setting}-{seed}",
                            "algorithm": algorithm, "lake": lake, "environment": env,
                            "setting": setting, "seed": seed, "episodes": 100_000,
                            "ratio_reaching": gen.uniform(0.0001, 0.9),
                            "ratio_falling": gen.uniform(0.1, 0.9),
                            "ratio_timeout": gen.uniform(0.1, 0.6),
                            "first_success": float(gen.integers(1000, 99_999)),
                            "episodes_to_correct": episodes, "episodes_to_optimal": episodes,
                            "final_path_length": float(gen.integers(18, 40)) if found else None,
                            "success_probability": gen.uniform(0, 1), "found_correct": found,
                            "found_optimal": found})
    return pd.DataFrame(rows)


def test_wide_tables_fit_1400_pixels(tmp_path):
    """Tables 1-6 (ours and the report's number in one cell), the extra columns and the best
    settings fit a 1400-pixel-wide window; in a 900-pixel one some must scroll (so the count
    can fail)."""
    exe = _chromium()
    results = wide_results()
    page = tmp_path / "wide.html"
    page.write_text(render_html(title="wide", intro=[], tables=build_tables(results),
                                claims=[], figures=[], best=best_settings(results)))
    dom = _dump_dom(exe, page, tmp_path / "profile")
    assert _count(dom, "tables-total") == 8 * 3 + 1
    assert _count(dom, "tables-wide") == 0
    narrow = _dump_dom(exe, page, tmp_path / "profile", width=900)
    assert _count(narrow, "tables-wide") > 0
