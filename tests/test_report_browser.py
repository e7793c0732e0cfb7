"""report.html in a real browser: headless Chromium loads the page, an inline script counts the
images that decoded (``complete && naturalWidth > 0``) into ``document.body.dataset``, and the
dumped DOM must show every image loaded.

Skips when Chromium is missing, unless ``$CI`` is set (then the missing browser is a failure).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import pytest

import frozenlab
from frozenlab.report import MemorySource, make_report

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


def test_every_image_loads_in_chromium(report_html, tmp_path):
    exe = _chromium()
    html = report_html.html
    expected = len(report_html.figures) + len(report_html.gifs)
    assert expected == len(re.findall(r"<img ", html.read_text()))
    profile = tmp_path / "profile"
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--disable-dev-shm-usage", f"--user-data-dir={profile}",
           "--virtual-time-budget=10000", "--dump-dom", html.resolve().as_uri()]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    except subprocess.TimeoutExpired:
        pytest.fail("chromium did not finish within 90 s")
    assert done.returncode == 0, done.stderr[-2000:]
    dom = done.stdout
    ok = re.search(r'data-images-ok="(\d+)"', dom)
    total = re.search(r'data-images-total="(\d+)"', dom)
    assert ok and total, f"the page's load script did not run; stderr: {done.stderr[-1000:]}"
    assert int(total.group(1)) == expected
    assert int(ok.group(1)) == expected
