"""``frozenlab init``: the shipped examples, written as they are, run by ``frozenlab run`` and
read by ``load_results``; an existing file is refused unless ``--force``."""

from __future__ import annotations

import fnmatch
import json
import tomllib
from pathlib import Path

import pytest

from frozenlab.cli import main
from frozenlab.study import load_results, read_study
from helpers import one_line_error, snapshot

ROOT = Path(__file__).parents[1]
EXAMPLES = ROOT / "src" / "frozenlab" / "examples"


@pytest.mark.slow  # a study of 16 runs: seconds, most of them loading the kernels
def test_init_writes_a_study_that_runs_as_it_is(tmp_path, capsys):
    path = tmp_path / "first.toml"
    assert main(["init", str(path)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert path.read_bytes() == (EXAMPLES / "starter.toml").read_bytes()
    study = read_study(path)
    assert study.name == "first"  # the file's stem: the example leaves name to it
    # the counts the file's comments give
    assert (len(study.cells), len(study.runs)) == (16, 80)
    out = tmp_path / "results"
    assert main(["run", str(path), "--out", str(out), "--workers", "1", "--seeds", "1",
                 "--quiet"]) == 0
    df = load_results(out)
    assert len(df) == 16 and set(df["seed"]) == {0}
    assert set(df["algorithm"]) == {"sarsa", "q_learning"}
    assert set(df["environment"]) == {"original", "reshaped"}
    assert sorted(set(df["setting"])) == sorted(
        f"epsilon={eps},alpha={alpha}" for eps in ("0.1", "linear:1:0.01:50%")
        for alpha in ("0.1", "0.5"))
    # the share reads as half of the 2000 episodes of each run
    linear = df[df["setting"].str.startswith("epsilon=linear")]
    assert set(linear["epsilon.episodes"]) == {1000}
    assert df["ratio_reaching"].between(0, 1).all()


def test_an_existing_file_is_refused_unless_force(tmp_path, capsys):
    path = tmp_path / "study.toml"
    path.write_text("# mine\n")
    before = snapshot(tmp_path)
    assert main(["init", str(path)]) != 0
    assert "exists" in one_line_error(capsys.readouterr().err)
    assert snapshot(tmp_path) == before
    assert main(["init", str(path), "--force", "--example", "sweep"]) == 0
    assert path.read_bytes() == (EXAMPLES / "sweep.toml").read_bytes()


def test_the_list_is_the_examples_folder(capsys):
    files = sorted(p.stem for p in EXAMPLES.glob("*.toml"))
    assert {"starter", "sweep"} <= set(files)
    assert main(["init", "--list", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [x["name"] for x in listed] == files
    for x in listed:
        path = EXAMPLES / f"{x['name']}.toml"
        study = read_study(path)
        assert (x["cells"], x["runs"]) == (len(study.cells), len(study.runs))
        assert x["description"] == tomllib.loads(path.read_text())["description"]
    assert main(["init", "--list"]) == 0
    text = capsys.readouterr().out
    assert all(name in text for name in files)


def test_the_manual_names_every_shipped_example():
    """Issue 19 (found 2): docs/examples/sweep.toml was linked from nowhere. The manual the
    README links names each example the package ships, with the command that writes it."""
    manual = " ".join((ROOT / "docs" / "studies.md").read_text(encoding="utf-8").split())
    assert "`frozenlab init FILE --example NAME`" in manual
    for path in EXAMPLES.glob("*.toml"):
        assert f"`{path.stem}`" in manual, path.stem


def test_init_json_names_what_it_wrote(tmp_path, capsys):
    path = tmp_path / "s.toml"
    assert main(["init", str(path), "--example", "sweep", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == {"file": str(path), "example": "sweep",
                       "description": read_study(path).description, "cells": 480,
                       "runs": 2400}


def test_the_examples_are_package_data():
    """pyproject.toml ships every example file with the package."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["frozenlab"]
    for path in EXAMPLES.glob("*.toml"):
        rel = str(path.relative_to(ROOT / "src" / "frozenlab"))
        assert any(fnmatch.fnmatch(rel, p) for p in patterns), rel
    assert (EXAMPLES / "__init__.py").is_file()  # a package: importlib.resources finds it
    assert any(fnmatch.fnmatch("examples/studies.md", p) for p in patterns)


def test_the_manual_is_docs_studies_md(capsys):
    """`frozenlab init --manual` prints the manual of the format, which is docs/studies.md
    itself (the package's ``examples/studies.md`` is a link to it: one text)."""
    from frozenlab.examples import manual_text

    docs = (ROOT / "docs" / "studies.md").read_text(encoding="utf-8")
    assert manual_text() == docs
    assert main(["init", "--manual"]) == 0
    assert capsys.readouterr().out == docs


@pytest.mark.slow  # builds the wheel: about ten seconds
def test_the_wheel_ships_the_examples_and_the_manual(tmp_path):
    """Issue 19 (found 2): `pip install` shipped neither the examples nor the manual. The
    wheel built from the source tree holds every example and the manual's text (not a link)."""
    import shutil
    import subprocess
    import sys
    import zipfile

    tree = tmp_path / "tree"
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        (tree / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, tree / name)
    (tree / "docs").mkdir()
    shutil.copy(ROOT / "docs" / "studies.md", tree / "docs" / "studies.md")
    shutil.copytree(ROOT / "src", tree / "src", symlinks=True,
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", str(tree), "--no-deps",
                           "--no-build-isolation", "-q", "-w", str(tmp_path / "wheel")],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    (wheel,) = (tmp_path / "wheel").glob("frozenlab-*.whl")
    with zipfile.ZipFile(wheel) as z:
        assert z.read("frozenlab/examples/studies.md") == \
            (ROOT / "docs" / "studies.md").read_bytes()
        for path in EXAMPLES.glob("*.toml"):
            assert z.read(f"frozenlab/examples/{path.name}") == path.read_bytes()


def test_the_readme_shows_the_starter_study():
    """The study the README shows in full is the example, its comments left out."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    marker = "<!-- starter study: tests/test_cli_init.py checks it is " \
             "src/frozenlab/examples/starter.toml -->\n```toml\n"
    block = text.split(marker, 1)[1].split("```", 1)[0]
    assert tomllib.loads(block) == tomllib.loads((EXAMPLES / "starter.toml").read_text())


def test_the_readme_and_run_help_point_to_the_manual(capsys):
    """Issue 19 (found 2): the README never said where the study format is; it links the
    manual and the tutorial (files that exist), and `frozenlab run --help` names the manual."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    for link in ("docs/studies.md", "docs/tutorial.ipynb"):
        assert f"]({link})" in text and (ROOT / link).is_file()
    assert main(["run", "--help"]) == 0
    assert "docs/studies.md" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("args,needle", [
    ([], "FILE: missing"),
    (["{tmp}"], "is a directory"),
    (["{tmp}/no/such/s.toml"], "does not exist"),
    (["{tmp}/s.toml", "--example", "nope"], "--example 'nope': expected one of"),
    (["--list", "{tmp}/s.toml"], "--list: lists the examples and writes nothing"),
    (["--manual", "{tmp}/s.toml"], "--manual: prints the manual and writes nothing"),
])
def test_bad_input_is_one_line(tmp_path, capsys, args, needle):
    before = snapshot(tmp_path)
    code = main(["init", *(a.format(tmp=tmp_path) for a in args)])
    assert code != 0
    assert needle in one_line_error(capsys.readouterr().err)
    assert snapshot(tmp_path) == before
