"""The command line under a corpus of good and bad inputs (tests/corpus/cli_args.txt, one test
per row): a good one exits 0, a bad one exits non-zero with one clear line and writes nothing;
neither prints a traceback."""

from __future__ import annotations

import os
import shlex
import stat
from pathlib import Path

import pytest

from frozenlab.cli import main
from helpers import one_line_error, snapshot

CORPUS = Path(__file__).parent / "corpus" / "cli_args.txt"
ROWS = [
    tuple(line.split("\t", 1))
    for line in CORPUS.read_text().splitlines()
    if line.strip() and not line.startswith("#")
]


@pytest.mark.parametrize("kind,args", ROWS, ids=[f"{k}:{a}" for k, a in ROWS])
def test_cli_input(kind, args, tmp_path, capsys):
    work = tmp_path / "work"
    work.mkdir()
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, stat.S_IRUSR | stat.S_IXUSR)
    text_file = tmp_path / "notes.txt"
    text_file.write_text("this is not a lake\n")
    assert kind in ("ok", "error"), f"corpus row {args!r}: kind {kind!r}, expected ok or error"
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
