"""The docs site: `mkdocs build --strict` passes offline and holds what it should (the README as
its home page with working links and pictures, the API reference from the docstrings, the
boxes beside their source, the tutorial); the code on the algorithms page runs; the hooks that
adapt the README's links and the docstrings' roles do what they say."""

from __future__ import annotations

import html
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _hook(name: str):
    path = DOCS / "hooks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"docs_hook_{name}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _config() -> dict:
    class Loader(yaml.SafeLoader):  # mkdocs.yml may hold !ENV or !relative tags: none here
        pass

    return yaml.load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"), Loader=Loader)


def test_the_configuration_downloads_nothing():
    config = _config()
    assert config["theme"]["name"] == "material" and config["theme"]["font"] is False
    plugins = {next(iter(p)) if isinstance(p, dict) else p: p for p in config["plugins"]}
    # search (lunr, built in), the notebook shown as committed, the API from the sources
    assert set(plugins) == {"search", "mkdocs-jupyter", "mkdocstrings"}
    assert plugins["mkdocs-jupyter"]["mkdocs-jupyter"]["execute"] is False
    python = plugins["mkdocstrings"]["mkdocstrings"]["handlers"]["python"]
    assert "import" not in python and "inventories" not in python  # no remote objects.inv
    assert config["strict"] is True


def test_readme_links_are_made_relative_to_docs():
    readme = _hook("readme")
    text = ("![lake](docs/lake-4x4.png) see [docs/design.md](docs/design.md), "
            "[LICENSE](LICENSE), [the bench](benchmarks/README.md), [pypi](https://pypi.org/x), "
            "[up](#set-up)")
    assert readme.readme_for_site(text) == (
        "![lake](lake-4x4.png) see [docs/design.md](design.md), `LICENSE`, the bench "
        "(`benchmarks/README.md`), [pypi](https://pypi.org/x), [up](#set-up)")


def test_every_relative_link_of_the_readme_works_on_github_and_in_the_site():
    readme = _hook("readme")
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    link = re.compile(r"\]\(([^)\s#]+)\)")
    targets = [t for t in link.findall(text) if not re.match(r"[a-z]+:", t)]
    assert targets and all((ROOT / t).exists() for t in targets), \
        [t for t in targets if not (ROOT / t).exists()]  # from the root, as GitHub reads it
    site = [t for t in link.findall(readme.readme_for_site(text)) if not re.match(r"[a-z]+:", t)]
    assert len(site) == sum(t.startswith("docs/") for t in targets)
    assert all((DOCS / t).exists() for t in site)  # from docs/, as the site reads it


def test_sphinx_roles_become_code_spans():
    roles = _hook("roles")
    assert roles.plain_roles("a :class:`~frozenlab.TabularModel`, :func:`frozenlab.train`, "
                             ":mod:`.books` and ``x``") == \
        "a `TabularModel`, `frozenlab.train`, `books` and ``x``"


@pytest.mark.slow
def test_the_algorithms_page_code_runs():
    blocks = re.findall(r"```python\n(.*?)```", (DOCS / "algorithms.md").read_text("utf-8"),
                        flags=re.S)
    assert len(blocks) == 2
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/algorithms.md", "exec"), namespace)  # noqa: S102
    assert namespace["slow"].q.shape == (100, 4)  # the second block's 10x10 lake


@pytest.mark.slow
def test_the_site_builds_strictly(tmp_path):
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
                           str(ROOT / "mkdocs.yml"), "--site-dir", str(site)],
                          cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "WARNING" not in done.stderr
    assert not (tmp_path / ".cache").exists() and not (ROOT / ".cache").exists()

    home = (site / "index.html").read_text(encoding="utf-8")
    assert "Set up" in home and "Train one learner" in home  # the README's sections
    pictures = re.findall(r'<img[^>]* src="([^"]+)"', home)
    assert "lake-4x4.png" in pictures and all((site / p).exists() for p in pictures)
    for page in site.rglob("*.html"):
        assert "fonts.googleapis" not in page.read_text(encoding="utf-8"), page

    api = (site / "api" / "training" / "index.html").read_text(encoding="utf-8")
    assert "Train one learner and return" in api  # train()'s docstring
    assert ":class:" not in api
    boxes = html.unescape(re.sub(r"<[^>]+>", "", (site / "algorithms" / "index.html")
                                 .read_text(encoding="utf-8")))  # the text, highlighting off
    for box in ("monte_carlo", "sarsa", "q_learning", "expected_sarsa", "double_q"):
        assert f"frozenlab.plain.{box}" in boxes
    assert "Q(S, A) ← Q(S, A) + α[R + γQ(S', A') - Q(S, A)]" in boxes  # SARSA's box
    assert "A2 = lake.epsilon_greedy(Q, S2, eps)" in boxes  # and its source
    tutorial = (site / "tutorial" / "index.html").read_text(encoding="utf-8")
    assert "Tutorial: learning to cross the Frozen Lake" in tutorial
    assert not re.search(r'href="[^"#:]+\.md', tutorial)  # the notebook's links made pages
    assert 'href="../algorithms/"' in tutorial
