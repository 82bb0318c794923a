"""The repositories the acceptance tests share, each made once per session:

- ``published``: a copy of the tracked files, on a smaller experiment set (the default
  experiment alone, 2,048 cases, smaller Sobol', bootstrap and band settings: every stage
  runs, on less), ``dvc repro`` run in it and its lock, metrics and code committed: what
  a user clones.
- ``clean_clone``: ``git clone`` of it with nothing in DVC's cache, then ``dvc repro``:
  what a new user has after the quickstart's first line. Its ``git status`` and lock are
  taken at once, before any test changes it.

Each costs one whole ``dvc repro`` (the two are the only ones from an empty cache).
Both start with numba's cache of the kernel as the test run has it (the compiled code,
valid for sources of the same bytes and times): a clean clone from DVC's point of view,
which does not pay the kernel's compilation again (minutes on two cores). The acceptance
tier runs last, when the other tiers have compiled it.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
#: The one experiment of the acceptance repositories, under its own name: the README's
#: commands run on it as written.
NAME = "default"
N_CASES = 2048


def dvc_env() -> dict[str, str]:
    return {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", "DVC_NO_ANALYTICS": "1"}


def run_dvc(repo: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = dvc_env()
    dvc = shutil.which("dvc", path=env["PATH"]) or str(BIN / "dvc")
    proc = subprocess.run([dvc, *args], cwd=repo, env=env, capture_output=True, text=True)
    if check and proc.returncode != 0:
        raise AssertionError(f"dvc {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


def run_git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo,
                          check=True, capture_output=True, text=True).stdout


def _copy_tracked_files(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                           cwd=ROOT, check=True, capture_output=True).stdout.decode().split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if not src.is_file() or name.startswith(("outputs/", "metrics/", "data/processed/")) \
                or name == "dvc.lock":
            continue
        target = dst / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target)


def _copy_numba_cache(src: Path, dst: Path) -> None:
    """numba's cache files of the package (``__pycache__/*.nbi``, ``*.nbc``) from src to dst,
    and each source file's times, which numba's index checks, onto dst's copy of it."""
    for cache in (src / "pipeline").rglob("__pycache__/*.nb[ic]"):
        target = dst / cache.relative_to(src)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(cache, target)
    for source in (src / "pipeline").rglob("*.py"):
        target = dst / source.relative_to(src)
        if target.is_file() and target.read_bytes() == source.read_bytes():
            stat = source.stat()
            os.utime(target, ns=(stat.st_atime_ns, stat.st_mtime_ns))


def pytest_collection_modifyitems(session, config, items):
    """The acceptance tier last: it reuses the kernel the other tiers compiled."""
    here = Path(__file__).parent
    items.sort(key=lambda item: here in Path(str(item.fspath)).parents)


def _smaller_experiment_set(dst: Path) -> None:
    """The default experiment alone, at 2,048 cases; its file edited in place (its
    comments and every other line as shipped), params.yaml's settings made smaller."""
    experiment = dst / "experiments" / f"{NAME}.yaml"
    text, count = re.subn(r"(?m)^(  n: )\d+", rf"\g<1>{N_CASES}", experiment.read_text())
    assert count == 1, "experiments/default.yaml: no `sampling.n` line to make smaller"
    experiment.write_text(text)
    params = yaml.safe_load((dst / "params.yaml").read_text())
    params["experiments"] = [NAME]
    params["simulate"].update(chunk_size=500, band_points=61, band_points_normalized=41)
    params["sobol"]["n_base"] = 128
    params["calibration"]["n_bootstrap"] = 200
    (dst / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))


@pytest.fixture(scope="session")
def published(tmp_path_factory) -> Path:
    """The copy of the repository with its pipeline run and committed (see the module)."""
    dst = tmp_path_factory.mktemp("published")
    _copy_tracked_files(dst)
    _copy_numba_cache(ROOT, dst)
    _smaller_experiment_set(dst)
    run_git(dst, "init", "-q")
    run_git(dst, "add", "-A")
    run_git(dst, "commit", "-qm", "copy")
    run_dvc(dst, "repro")
    run_git(dst, "add", "-A")
    run_git(dst, "commit", "-qm", "lock and metrics")
    return dst


@dataclass(frozen=True)
class Clone:
    path: Path
    status: str      # git status --porcelain right after the first dvc repro
    lock_diff: str   # git diff dvc.lock then
    dvc_status: str  # dvc status then


@pytest.fixture(scope="session")
def clean_clone(published, tmp_path_factory) -> Clone:
    """``git clone`` of the published copy and ``dvc repro`` from an empty cache."""
    path = tmp_path_factory.mktemp("clone") / "repo"
    subprocess.run(["git", "clone", "-q", str(published), str(path)], check=True, capture_output=True)
    _copy_numba_cache(published, path)
    run_dvc(path, "repro")
    return Clone(path, run_git(path, "status", "--porcelain"), run_git(path, "diff", "dvc.lock"),
                 run_dvc(path, "status").stdout)
