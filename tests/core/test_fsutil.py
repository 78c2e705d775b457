"""Atomic replacement and capped reading: nothing the user has is ever lost."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from petrictl.errors import InputError
from petrictl.fsutil import atomic_write, atomic_writer, read_bytes_capped


def test_atomic_write_replaces_and_leaves_no_temporaries(tmp_path: Path) -> None:
    target = tmp_path / "net.yaml"
    target.write_text("old")
    atomic_write(target, "new")
    assert target.read_text() == "new"
    assert os.listdir(tmp_path) == ["net.yaml"]


def test_failure_inside_the_writer_keeps_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "net.yaml"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_writer(target) as fh:
        fh.write("half")
        raise RuntimeError("crash while writing")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["net.yaml"]


def test_missing_directory_is_input_error_and_not_created(tmp_path: Path) -> None:
    target = tmp_path / "no" / "such" / "net.yaml"
    with pytest.raises(InputError, match="does not exist"):
        atomic_write(target, "x")
    assert not (tmp_path / "no").exists()


def test_writing_onto_a_directory_is_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="is a directory"):
        atomic_write(tmp_path, "x")


def test_read_capped_refuses_missing_directories_and_large_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such file"):
        read_bytes_capped(tmp_path / "missing")
    with pytest.raises(InputError, match="directory"):
        read_bytes_capped(tmp_path)
    big = tmp_path / "big"
    big.write_bytes(b"x" * 101)
    with pytest.raises(InputError, match="limit"):
        read_bytes_capped(big, cap=100)
    assert read_bytes_capped(big, cap=101) == b"x" * 101


def test_output_below_a_regular_file_says_so(tmp_path: Path) -> None:
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    with pytest.raises(InputError, match="is not a directory"):
        atomic_write(blocker / "net.yaml", "x")
