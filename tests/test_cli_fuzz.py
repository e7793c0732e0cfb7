"""The command line under a corpus of good and bad inputs (tests/corpus/cli_args.txt): every bad
one exits non-zero with one clear line, no traceback, and writes nothing."""

from __future__ import annotations

import os
import shlex
import stat
from pathlib import Path

import pytest

from frozenlab.cli import main

CORPUS = Path(__file__).parent / "corpus" / "cli_args.txt"
ROWS = [
    tuple(line.split("\t", 1))
    for line in CORPUS.read_text().splitlines()
    if line.strip() and not line.startswith("#")
]


def test_corpus_is_large():
    assert len(ROWS) >= 70
    assert sum(1 for kind, _ in ROWS if kind == "error") >= 60


@pytest.mark.parametrize("kind,args", ROWS, ids=[f"{k}:{a}" for k, a in ROWS])
def test_cli_input(kind, args, tmp_path, capsys, one_line_error, snapshot):
    work = tmp_path / "work"
    work.mkdir()
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, stat.S_IRUSR | stat.S_IXUSR)
    text_file = tmp_path / "notes.txt"
    text_file.write_text("this is not a lake\n")
    argv = [a.format(tmp=work, ro=ro, file=text_file) for a in shlex.split(args)]
    before = snapshot(work)
    try:
        code = main(argv)
    except SystemExit as exc:  # --help exits through click
        code = exc.code or 0
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "Traceback" not in out
    if kind == "ok":
        assert code == 0, err
    else:
        assert code != 0
        one_line_error(err)
        assert snapshot(work) == before  # nothing written
