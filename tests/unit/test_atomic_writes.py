"""Atomic writes: a failed write leaves the target as it was; a write killed with no
chance to clean up leaves only a hidden temporary, which the next write of the same
target removes, so that no later stage or DVC takes it for an output."""

import subprocess
import sys
from pathlib import Path

import pytest

from pipeline import io

ROOT = Path(__file__).resolve().parents[2]


def _killed_write(target: Path) -> None:
    """A process that dies in the middle of an atomic write, as under kill -9."""
    script = ("import os, sys; from pipeline import io\n"
              "with io.atomic_path(sys.argv[1]) as staged:\n"
              "    staged.write_text('half')\n"
              "    os._exit(9)\n")
    run = subprocess.run([sys.executable, "-c", script, str(target)], cwd=ROOT)
    assert run.returncode == 9


def _entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_failed_write_leaves_the_target_as_it_was(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("before")
    with pytest.raises(RuntimeError), io.atomic_path(target) as staged:
        staged.write_text("after")
        raise RuntimeError("failed")
    assert target.read_text() == "before"
    assert _entries(tmp_path) == ["out.json"]


def test_a_killed_write_leaves_a_hidden_temporary_that_the_next_write_removes(tmp_path):
    target = tmp_path / "part-00001.parquet"
    _killed_write(target)
    left = _entries(tmp_path)
    assert len(left) == 1 and left[0].startswith(".part-00001.parquet.") and left[0].endswith(".tmp")
    assert not target.exists()
    io.write_text(target, "whole")
    assert _entries(tmp_path) == ["part-00001.parquet"]
    assert target.read_text() == "whole"


def test_the_next_write_removes_only_its_own_targets_temporaries(tmp_path):
    # "figures" is a prefix of "figures.png": a write of one leaves the other's alone
    _killed_write(tmp_path / "figures.png")
    _killed_write(tmp_path / "figures")
    io.write_text(tmp_path / "figures", "whole")
    left = [name for name in _entries(tmp_path) if name != "figures"]
    assert len(left) == 1 and left[0].startswith(".figures.png.")
    io.remove_staging_leftovers(tmp_path)
    assert _entries(tmp_path) == ["figures"]


def test_a_killed_directory_write_is_removed_by_the_next_one(tmp_path):
    target = tmp_path / "figures"
    _killed_write(target)
    with io.atomic_path(target) as staged:
        staged.mkdir()
        (staged / "a.png").write_text("a")
    assert _entries(tmp_path) == ["figures"]
    assert _entries(target) == ["a.png"]
