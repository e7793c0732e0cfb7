"""The report of one's own study: what it compares with (``target``: the study's key, or
``frozenlab report --target report|none|FILE``), which setting its tables show (``--setting
best|closest``), its title and counts, and that it is replaced whole (an interrupted report
leaves the previous one as it was)."""

from __future__ import annotations

import json
import os

import pandas as pd
import pytest

import frozenlab.report.build as build_mod
from frozenlab.cli import main
from frozenlab.report import make_report, study_target
from frozenlab.report.reference import load_reference
from frozenlab.study import read_study
from frozenlab.study.checker import StudyError
from helpers import finished_study, one_line_error, snapshot, write_study

STUDY = """\
    name = "mine"
    description = "Q-learning and SARSA over alpha"
    seeds = 2
    algorithms = ["sarsa", "q_learning"]
    [[lakes]]
    map = "4x4"
    episodes = 200
    max_steps = 100
    [environments]
    original = {}
    valid = { actions = "valid" }
    [hyperparameters.default]
    alpha = ["0.1", "0.5"]
    q_init = 0.0                  # not optimistic: some episodes are cut at 100 moves
"""


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return finished_study(tmp_path_factory.mktemp("target"), STUDY)


def test_the_target_key_of_a_study(tmp_path):
    assert read_study(write_study(tmp_path, STUDY.replace("    ", ""))).target == "none"
    text = 'target = "report"\n' + STUDY.replace("    ", "")
    assert read_study(write_study(tmp_path, text)).target == "report"
    with pytest.raises(StudyError, match=r"target: expected 'report' .* or 'none', got 'x.json'"):
        read_study(write_study(tmp_path, 'target = "x.json"\n' + STUDY.replace("    ", "")))


def test_a_study_of_ones_own_compares_with_nothing(study, tmp_path):
    assert json.loads((study / "study.json").read_text())["target"] == "none"
    assert study_target(study) == "none"
    built = make_report(study, tmp_path / "r", workers=1)
    md = built.markdown.read_text()
    assert md.startswith("# frozenlab report: the study 'mine'\n")
    # the counts: every run, each (lake, algorithm) at one of its 2 settings
    assert "Q-learning and SARSA over alpha. 16 finished runs from" in md
    assert "A grid study: 2 settings per lake and algorithm" in md
    assert "one setting (8 of the 16 runs), the best one" in md
    # numbered after the study, nothing compared, no claims
    assert "### Table 1: SARSA on the 4x4 lake" in md and "### Table 2: Q-learning" in md
    assert "(report)" not in md and "not in the report" not in md
    assert "informative report numbers" not in md and "## The report's claims" not in md
    # nor does it read as the ME5406 report (review of issue 19)
    for words in ("Figure 11", "Compared with the report's episode number",
                  "The report's number is one run", "under the report's protocol",
                  "the report's own reading"):
        assert words not in md, words
    assert "One run per cell" in md
    # the long episodes (its runs cut some, at 100 moves) speak of runs without a step limit
    long = md.split("## Long episodes", 1)[1].split("\n## ", 1)[0]
    assert "With no step limit an episode ends only at the goal or in a hole" in long
    assert "report" not in long and "ME5406" not in long
    assert not built.claims and json.loads(built.claims_json.read_text()) == []
    assert built.tables["report"].isna().all()
    assert built.tables["report_within_runs"].isna().all()
    csv = pd.read_csv(built.tables_csv)
    assert csv["shown"].sum() == len(built.tables) and (~csv["shown"]).sum() > 0


def test_the_report_as_target_and_a_target_file(study, tmp_path):
    against = make_report(study, tmp_path / "a", workers=1, target="report")
    reference = load_reference()["tables"]
    tables = against.tables
    # the report's numbering (SARSA 4x4 is its Table 3, Q-learning 4x4 its Table 5)
    assert sorted(tables["table"].unique()) == [3, 5]
    row = tables[(tables["algorithm"] == "sarsa") & (tables["environment"] == "valid")
                 & (tables["metric"] == "ratio_reaching")].iloc[0]
    assert row["report"] == reference["sarsa"]["4x4"]["valid"][0]
    # a target file of one's own, numbered 1, 2
    target = {"tables": {"sarsa": {"4x4": {"original": [0.5, 0.5, 100, 6]}},
                         "q_learning": {"4x4": {"original": [0.25, 0.75, None, 6]}}},
              "source": "my published table"}
    path = tmp_path / "target.json"
    path.write_text(json.dumps(target))
    mine = make_report(study, tmp_path / "f", workers=1, target=str(path), setting="best")
    t = mine.tables
    assert sorted(t["table"].unique()) == [1, 2]
    got = t[(t["algorithm"] == "q_learning") & (t["environment"] == "original")].set_index(
        "metric")
    assert got.loc["ratio_reaching", "report"] == 0.25
    assert bool(got.loc["episodes_to_plateau", "report_never"])
    assert t[t["environment"] == "valid"]["report"].isna().all()  # the file has no valid row
    text = mine.markdown.read_text()
    assert "my published table" in text and "beside the target's number" in text
    assert "the report's single-run number" not in text


def test_report_command_target_and_setting(study, tmp_path, capsys, monkeypatch):
    # a file named like a keyword does not win over the keyword
    monkeypatch.chdir(tmp_path)
    (tmp_path / "report").write_text("not json")
    out = tmp_path / "cli"
    assert main(["report", str(study), "--out", str(out), "--target", "report",
                 "--setting", "closest", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert any("(report " in line for line in data["tables"])
    assert [c["number"] for c in data["claims"]] == [1, 2, 3, 4, 5]
    for args, words in ((["--setting", "worst"], "--setting: expected best or closest"),
                        (["--target", "missing.json"], "--target: target file 'missing.json' "
                                                      "does not exist"),
                        (["--target", "none", "--setting", "closest"],
                         "--setting closest: there is no target")):
        before = snapshot(out)
        assert main(["report", str(study), "--out", str(out), *args]) != 0
        assert words in one_line_error(capsys.readouterr().err)
        assert snapshot(out) == before  # the report already there is untouched


def test_an_interrupted_report_leaves_the_old_one(study, tmp_path, monkeypatch):
    def broken(**_):
        raise KeyboardInterrupt

    out = tmp_path / "r"
    with monkeypatch.context() as patch:  # a first report, interrupted: no folder at all
        patch.setattr(build_mod, "render_html", broken)
        with pytest.raises(KeyboardInterrupt):
            make_report(study, out, workers=1)
        assert list(tmp_path.iterdir()) == []  # no empty figures/ or gifs/, no staging
    make_report(study, out, workers=1)
    before = snapshot(out)
    monkeypatch.setattr(build_mod, "render_html", broken)
    with pytest.raises(KeyboardInterrupt):
        make_report(study, out, workers=1, target="report")
    assert snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["r"]  # no staging folder left behind


def test_a_report_replaces_a_report_folder_only(study, tmp_path):
    out = tmp_path / "r"
    make_report(study, out, workers=1)
    (out / "figures" / "stale.png").write_bytes(b"a figure an older report drew")
    make_report(study, out, workers=1)
    assert not (out / "figures" / "stale.png").exists() and (out / "report.html").is_file()
    mine = tmp_path / "notes"
    mine.mkdir()
    (mine / "thesis.tex").write_text("mine")
    with pytest.raises(ValueError, match=r"^--out '.*notes': exists and is not a report folder"):
        make_report(study, mine, workers=1)
    assert os.listdir(mine) == ["thesis.tex"]


def test_a_report_folder_holding_a_users_files_is_refused_and_kept(study, tmp_path,
                                                                   monkeypatch):
    """A folder with a report.md and files a report does not write (a thesis, data, notes
    added to an old report) would lose them when the report replaces it whole: refused in
    one line, every byte kept. So is the current folder, which cannot be swapped."""
    paper = tmp_path / "paper"
    (paper / "data").mkdir(parents=True)
    (paper / "report.md").write_text("mine")
    (paper / "thesis.tex").write_text("mine")
    (paper / "data" / "x.csv").write_text("1")
    before = snapshot(paper)
    with pytest.raises(ValueError, match=r"^--out '.*paper': holds data, thesis.tex, which a "
                                         r"report does not write; the report replaces its "
                                         r"folder whole"):
        make_report(study, paper, workers=1)
    assert snapshot(paper) == before
    out = tmp_path / "r"
    make_report(study, out, workers=1)
    (out / "notes.md").write_text("my notes")
    with pytest.raises(ValueError, match=r"holds notes.md, which a report does not write"):
        make_report(study, out, workers=1)
    assert (out / "notes.md").read_text() == "my notes"
    (out / "notes.md").unlink()
    monkeypatch.chdir(out)
    with pytest.raises(ValueError, match=r"^--out '\.': is the current folder or holds it"):
        make_report(study, ".", workers=1)
    assert (out / "report.md").is_file()


def test_the_report_folder_has_the_users_permissions_and_one_writer(study, tmp_path):
    """The folder is made as mkdir makes one (umask 022: 755, not a temporary folder's 700),
    and a second report of the same folder while one is written is refused in one line; no
    lock file is left beside the report."""
    from filelock import FileLock

    old = os.umask(0o022)
    try:
        make_report(study, tmp_path / "r", workers=1)
    finally:
        os.umask(old)
    assert (tmp_path / "r").stat().st_mode & 0o777 == 0o755
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]
    busy = FileLock(str(tmp_path / ".r.lock"), timeout=0)  # another report is writing it
    with busy, pytest.raises(ValueError, match=r"^--out '.*r': another frozenlab report is "
                                               r"writing it; wait for it to end$"):
        make_report(study, tmp_path / "r", workers=1)
    assert (tmp_path / "r" / "report.html").is_file()


def test_an_old_directory_takes_the_target_of_its_builtin_study(tmp_path):
    """A study.json written before studies had a target: a built-in study's directory is
    recognised by its fingerprint (the report, common, calibration and lakes studies compare
    with the report); another study's compares with nothing."""
    from frozenlab.study import builtin_study_path

    study = read_study(builtin_study_path("common"))
    old = study.to_dict()
    old.pop("target")
    (tmp_path / "study.json").write_text(json.dumps(old))
    assert study_target(tmp_path) == "report"
    old["name"] = "renamed"
    (tmp_path / "study.json").write_text(json.dumps(old))
    assert study_target(tmp_path) == "none"


def test_report_help_offers_the_target_and_the_setting(capsys):
    """Issue 19 (found 1): `frozenlab report --help` offered only --out and --json."""
    assert main(["report", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for option in ("--target", "--setting", "--out", "--json"):
        assert option in text
    assert "best" in text and "closest" in text and "none" in text
