"""The ``frozenlab train`` line of a run: pasted into the command line it computes the stored
run bit for bit, for every setting of the built-in report study and a seeded sample of the
settings of the other built-in studies (random lakes spelled by their rows); ``frozenlab
results`` and the report print one for each setting they show."""

from __future__ import annotations

import json
import random
import shlex

import numpy as np
import pytest

from frozenlab import LakeMap, train
from frozenlab.cli import main
from frozenlab.study import BUILTIN_STUDIES, builtin_study_path, read_study
from frozenlab.study.config import parse_study, train_kwargs
from frozenlab.study.resolved import train_line
from frozenlab.training import TrainingResult
from helpers import assert_same_bits, finished_study


def _cells(name: str, sample: int | None) -> list[dict]:
    study = read_study(builtin_study_path(name))
    cells = list(study.cells)
    if sample is not None and len(cells) > sample:
        cells = random.Random(25).sample(cells, sample)
    return [{**c, "seed": study.seeds[0]} for c in cells]


CASES = [(name, config) for name in BUILTIN_STUDIES
         for config in _cells(name, None if name == "report" else 10)]


def _paste(line: str, tmp_path) -> TrainingResult:
    words = shlex.split(line)
    assert words[:2] == ["frozenlab", "train"]
    saved = tmp_path / "run.npz"
    assert main([*words[1:], "-q", f"--save={saved}", "--json"]) == 0
    return TrainingResult.load(saved)


@pytest.mark.parametrize("name,config", CASES,
                         ids=[f"{n}-{c['lake']}-{c['environment']}-{c['algorithm']}-{i}"
                              for i, (n, c) in enumerate(CASES)])
def test_the_pasted_line_computes_the_stored_run(name, config, tmp_path, capsys):
    line = train_line(config)
    pasted = _paste(line, tmp_path)
    capsys.readouterr()
    stored = train(**train_kwargs(config))  # what the runner computes and stores
    assert pasted.config == stored.config, line
    assert_same_bits(pasted, stored)


def test_every_builtin_study_is_sampled():
    assert {n for n, _ in CASES} == set(BUILTIN_STUDIES)
    report = read_study(builtin_study_path("report"))
    assert sum(n == "report" for n, _ in CASES) == len(report.cells)
    assert all(sum(n == other for n, _ in CASES) >= 10 for other in BUILTIN_STUDIES)


def test_the_line_of_a_slippery_custom_run(tmp_path, capsys):
    """What the built-in studies lack: a slip, a check_every, rewards of one's own, a map of
    rows, every-visit Monte Carlo that skips cut episodes and an exponential ε."""
    study = parse_study("""
        seeds = [3]
        algorithms = ["mc"]
        [[lakes]]
        map = ["SFFH", "FHFF", "FFFG"]
        episodes = 200
        max_steps = 40
        [environments]
        mine = { rewards = [2.5, -3, -0.25], slip = 0.2 }
        [hyperparameters.mc]
        first_visit = false
        learn_truncated = false
        check_every = 7
        epsilon = "exponential:1:0.99:0.05"
        alpha = "visit_count"
        q_init = -0.5
    """.replace("\n        ", "\n"))
    config = study.runs[0]
    line = train_line(config)
    for words in ("--map=SFFH/FHFF/FFFG", "--rewards=2.5,-3,-0.25", "--slip=0.2",
                  "--check-every=7", "--every-visit", "--skip-truncated", "--q-init=-0.5",
                  "--epsilon=exponential:1:0.99:0.05", "--alpha=visit_count"):
        assert words in line.split(), (words, line)
    pasted = _paste(line, tmp_path)
    capsys.readouterr()
    assert_same_bits(pasted, train(**train_kwargs(config)))


def test_a_map_spelling_reads_back():
    lake = LakeMap(("SFFH", "FHFF", "FFFG"))
    assert lake.spelling == "SFFH/FHFF/FFFG"
    assert LakeMap.resolve(lake.spelling) == lake
    assert LakeMap.resolve("sffh/fhff/fffg") == lake
    assert LakeMap.builtin("10x10").spelling == "10x10"
    assert LakeMap.resolve("4x4").spelling == "4x4"


RANDOM_STUDY = """\
    name = "lines"
    seeds = [4, 2]
    algorithms = ["sarsa", "mc"]
    [[lakes]]
    map = { random = 5, holes = 0.2, seeds = [11] }
    episodes = 150
    [environments]
    original = {}
    reshaped = { rewards = "reshaped" }
    [hyperparameters.default]
    alpha = ["0.1", "0.3"]
"""


@pytest.fixture(scope="module")
def lines_study(tmp_path_factory):
    return finished_study(tmp_path_factory.mktemp("lines"), RANDOM_STUDY)


def _stored_q(directory, line: str):
    """The stored Q of the run a line names: its config is found by the line's seed among the
    study's runs with the same train line."""
    from frozenlab.study.store import load_q, load_study

    runs = load_study(directory)["runs"]
    match = [r for r in runs if train_line(r) == line]
    assert len(match) == 1, line
    return np.asarray(load_q(directory, match[0]["run_id"]))


def test_frozenlab_results_prints_a_line_per_setting_that_gives_its_stored_run(
        lines_study, tmp_path, capsys):
    assert main(["results", str(lines_study), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 1 * 2 * 2 * 2  # lake × environments × algorithms × α settings
    for row in rows:
        line = row["train"]
        assert "--seed=2 " in line  # the row's first seed
        assert "--map=" in line and "--map=4x4" not in line  # the random lake, by its rows
        pasted = _paste(line, tmp_path)
        capsys.readouterr()
        assert pasted.q.tobytes() == _stored_q(lines_study, line).tobytes(), line
    assert main(["results", str(lines_study)]) == 0
    table = capsys.readouterr().out
    assert "as one command" in table and table.count("frozenlab train -a ") == len(rows)
    assert main(["results", str(lines_study), "--by", "algorithm", "--json"]) == 0
    assert all("train" not in row for row in json.loads(capsys.readouterr().out))


def test_the_report_prints_each_rows_line_under_its_table(lines_study, tmp_path, capsys):
    from frozenlab.report import make_report

    built = make_report(lines_study, tmp_path / "r", workers=1)
    md = built.markdown.read_text()
    blocks = md.split("```sh\n")[1:]
    assert len(blocks) == 2  # one table per (lake, algorithm), each at its best setting
    for block in blocks:
        body = block.split("```", 1)[0].strip().splitlines()
        assert [b.startswith("# ") for b in body] == [True, False] * 2  # a row: label, line
        for line in body[1::2]:
            pasted = _paste(line, tmp_path)
            capsys.readouterr()
            assert pasted.q.tobytes() == _stored_q(lines_study, line).tobytes(), line
    html = built.html.read_text()
    assert html.count('<pre class="train">') == 2
    assert built.tables_md.read_text().count("```sh") == 2
