"""``DIR/results/_plan.json`` and ``DIR/results/_manifest.json``: what a simulation's
results were computed from, and that it finished.

Written by the simulate stage (:mod:`pipeline.montecarlo.store`). Their readers rely on:

- ``_plan.json``: ``cases.sha256``, the SHA-256 of the ``cases.parquet`` the results were
  computed from (its content, not its modification time), and ``cases.path``, its name;
- ``_manifest.json``: written last, ``complete`` true, the same ``plan``, ``parts`` (the
  results part files) and ``status_counts``.

Neither file holds anything that varies from run to run (no times), so a results folder
computed twice from the same cases and settings is byte-identical.

:func:`check_results_match_cases` is the check every reader of ``DIR/results`` makes: the
results are refused in one line (saying to rerun simulate) when the simulation has not
finished or was computed from other cases than the ``cases.parquet`` beside them.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pipeline.contracts.parts import check_parquet_file, check_simulation_files, file_sha256
from pipeline.errors import InputError, require_upstream
from pipeline.io import read_json_object

__all__ = ["CASES_FILE", "MANIFEST_FILE", "PLAN_FILE", "cases_digest", "cases_entry", "code_digest",
           "check_results_match_cases"]

#: Files inside an output folder DIR.
CASES_FILE = "cases.parquet"
PLAN_FILE = "results/_plan.json"
MANIFEST_FILE = "results/_manifest.json"


def cases_digest(path: str | os.PathLike) -> str:
    """SHA-256 of a file's content (hex), read in blocks of 1 MiB.

    Raises
    ------
    InputError
        The file is missing (the message names it).
    """
    return file_sha256(require_upstream(path, "sample"))


def cases_entry(path: str | os.PathLike) -> dict[str, Any]:
    """The ``cases`` entry of a plan: the file's name, size [bytes] and content hash."""
    p = Path(path)
    return {"path": p.name, "size": p.stat().st_size, "sha256": cases_digest(p)}


def code_digest(root: str | os.PathLike, sources: Iterable[str]) -> str:
    """SHA-256 (hex) of the Python sources that compute a simulation's parts: each file's
    path relative to ``root`` and its bytes, in path order. ``sources`` are files or
    folders (every ``*.py`` below) relative to ``root``. A plan carries it, so that parts
    computed by other code are never resumed from (their numbers may differ)."""
    base = Path(root)
    files: set[Path] = set()
    for name in sources:
        path = base / name
        files.update(path.rglob("*.py") if path.is_dir() else [path])
    digest = hashlib.sha256()
    for path in sorted(files, key=lambda p: p.relative_to(base).as_posix()):
        digest.update(path.relative_to(base).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def check_results_match_cases(out_dir: str | os.PathLike, verify: bool = False) -> dict[str, Any]:
    """Refuse ``DIR/results`` unless the simulation finished, was computed from the
    ``DIR/cases.parquet`` beside it, and its files are whole.

    Parameters
    ----------
    out_dir : path
        The output folder DIR.
    verify : bool
        Hash every part and histories.parquet against its record besides the cheap
        checks (footer, size, rows, case ids: :func:`pipeline.contracts.parts.check_simulation_files`).

    Returns
    -------
    dict
        The manifest (``DIR/results/_manifest.json``).

    Raises
    ------
    InputError
        The manifest is missing or not complete, the plan is missing or unreadable, the
        plan's cases hash is not the cases file's, cases.parquet is damaged, or a part of
        results/ or bands/ or histories.parquet is damaged (one line naming the file,
        saying to rerun simulate, or sample for the cases).
    """
    out = Path(out_dir)
    manifest_path, plan_path = out / MANIFEST_FILE, out / PLAN_FILE
    if not manifest_path.is_file():
        raise InputError(f"{manifest_path}: not found: the simulation has not finished "
                         "(rerun simulate)")
    manifest = read_json_object(manifest_path)
    if manifest.get("complete") is not True:
        raise InputError(f"{manifest_path}: complete: expected true, got "
                         f"{manifest.get('complete')!r}: the simulation has not finished "
                         "(rerun simulate)")
    if not plan_path.is_file():
        raise InputError(f"{plan_path}: not found: the results do not say what they were "
                         "computed from (rerun simulate)")
    plan = read_json_object(plan_path)
    entry = plan.get("cases")
    recorded = entry.get("sha256") if isinstance(entry, dict) else None
    if (out / CASES_FILE).is_file():
        check_parquet_file(out / CASES_FILE, first_case=0, mend="rerun sample, then simulate")
    actual = cases_digest(out / CASES_FILE)
    if recorded != actual or manifest.get("plan") != plan:
        raise InputError(f"{out / 'results'} were computed from other cases than "
                         f"{out / CASES_FILE} (plan sha256 {str(recorded)[:12]}, cases sha256 "
                         f"{actual[:12]}): rerun simulate")
    check_simulation_files(out, manifest, verify=verify)
    return manifest
