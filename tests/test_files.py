"""Atomic writes: a new file's mode comes from the umask, a replaced file keeps its own."""

from __future__ import annotations

import os

import pytest

from frozenlab import _files


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077, 0o002])
def test_new_files_get_0666_less_the_umask_and_the_umask_is_left_alone(tmp_path, mask):
    old = os.umask(mask)
    try:
        _files.atomic_write_text(tmp_path / "a.txt", "x")
        assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~mask
        assert os.umask(mask) == mask  # the write left the umask alone
        assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]  # no temporary file left
    finally:
        os.umask(old)


def test_a_replaced_file_keeps_its_mode(tmp_path):
    target = tmp_path / "b.txt"
    target.write_text("old")
    target.chmod(0o600)
    _files.atomic_write_text(target, "new")
    assert target.read_text() == "new" and target.stat().st_mode & 0o777 == 0o600


def test_a_failed_write_leaves_the_old_file_and_no_temporary_file(tmp_path):
    target = tmp_path / "c.txt"
    target.write_text("old")

    def fail(tmp: str) -> None:
        with open(tmp, "w") as fh:
            fh.write("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        _files.atomic_write(target, fail)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["c.txt"]


def test_a_missing_directory_is_one_clear_error(tmp_path):
    with pytest.raises(OSError, match="directory .* does not exist"):
        _files.atomic_write_text(tmp_path / "nowhere" / "d.txt", "x")
