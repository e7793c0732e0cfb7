"""Atomic writes: a new file's mode comes from the umask, read without changing it."""

from __future__ import annotations

import os

import pytest

from frozenlab import _files


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077, 0o002])
def test_new_files_get_0666_less_the_umask_and_the_umask_is_left_alone(tmp_path, mask):
    old = os.umask(mask)
    try:
        assert _files._umask() == mask
        assert os.umask(mask) == mask  # _umask() changed nothing
        _files.atomic_write_text(tmp_path / "a.txt", "x")
        assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~mask
    finally:
        os.umask(old)


def test_a_replaced_file_keeps_its_mode(tmp_path):
    target = tmp_path / "b.txt"
    target.write_text("old")
    target.chmod(0o600)
    _files.atomic_write_text(target, "new")
    assert target.read_text() == "new" and target.stat().st_mode & 0o777 == 0o600
