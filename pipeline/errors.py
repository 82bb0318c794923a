"""Errors that the command line reports as one line and a non-zero exit."""

from __future__ import annotations

import errno as errno_codes
import os
from pathlib import Path


class InputError(ValueError):
    """Bad input: the message names the file, the field or row, and what was expected."""


class OutputError(OSError):
    """An output that could not be written (no space left, a read-only or vanished
    folder): the message names the folder, the file and the cause; nothing of the file
    was left behind (:func:`pipeline.io.atomic_path`)."""


def output_error(path: object, exc: OSError) -> OutputError:
    """The :class:`OutputError` of a failed write of ``path``."""
    target = Path(str(path))
    code = exc.errno
    if code is None:  # pyarrow's text: "[Errno 28] No space left on device" inside it
        for candidate in (errno_codes.ENOSPC, errno_codes.EROFS, errno_codes.EACCES,
                          errno_codes.ENOENT, errno_codes.EDQUOT):
            if f"[Errno {candidate}]" in str(exc) or os.strerror(candidate) in str(exc):
                code = candidate
                break
    cause = _CAUSES.get(code, os.strerror(code) if code else str(exc).splitlines()[0] if str(exc) else
                        exc.__class__.__name__)
    name = errno_codes.errorcode.get(code, "") if code else ""
    return OutputError(code, f"{target.parent}: cannot write {target.name}: {cause}"
                             f"{f' ({name})' if name else ''}; nothing of it was kept")


_CAUSES = {errno_codes.ENOSPC: "no space left on the device",
           errno_codes.EROFS: "the folder is on a read-only file system",
           errno_codes.EACCES: "permission denied",
           errno_codes.ENOENT: "the folder vanished during the run",
           errno_codes.EDQUOT: "disk quota exceeded"}


#: Exit status of a stage stopped by Ctrl-C (128 + SIGINT), as a shell reports it.
INTERRUPTED_EXIT_CODE = 130


def require_upstream(path: str | os.PathLike | None, stage: str, needed_for: str = "") -> Path:
    """The one policy for an input that another stage writes: the path if the file is
    there, else a one-line refusal naming the file and the stage that writes it.

    Parameters
    ----------
    path : the file; None when none was given.
    stage : the stage that writes it (``"compare"``, ``"calibrate"``, ...).
    needed_for : what needs it (the experiment and its field, a stage), in the message.

    Raises
    ------
    InputError
        ``"<path>: not found (written by the <stage> stage; needed for <needed_for>)"``.
    """
    why = f"; needed for {needed_for}" if needed_for else ""
    if path is None:
        raise InputError(f"no file given (the one written by the {stage} stage{why})")
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: not found (written by the {stage} stage{why})")
    return p
