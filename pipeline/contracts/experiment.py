"""``DIR/experiment.json``: the resolved experiment, written by the sample stage.

The file is the experiment with every default filled in (``Experiment.to_dict`` of
:mod:`pipeline.experiments.schema`). Its readers rely on:

- ``name``: a non-empty string;
- ``sampling.seed``: an integer >= 0 (the seed of every random draw after sampling);
- ``dispersions`` (optional): dotted input name -> a mapping with the ``column`` of
  ``cases.parquet`` that holds its samples.

:func:`read_experiment_record` is the one reader: a missing file, a file that is not a
JSON object, or a missing or invalid field is refused with an :class:`InputError` naming
the file and the field. Nothing falls back to a default.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from pipeline.errors import InputError, require_upstream
from pipeline.io import read_json_object

__all__ = ["EXPERIMENT_FILE", "ExperimentRecord", "read_experiment_record"]

#: File name inside an output folder.
EXPERIMENT_FILE = "experiment.json"


@dataclass(frozen=True)
class ExperimentRecord:
    """A checked ``experiment.json``.

    Attributes
    ----------
    path : Path
        The file it was read from.
    name : str
        The experiment's name.
    seed : int
        ``sampling.seed`` [-].
    data : mapping
        The whole resolved experiment, read-only.
    """

    path: Path
    name: str
    seed: int
    data: Mapping[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The resolved experiment as a plain (deep-copied) dict."""
        return json.loads(json.dumps(self.data, default=dict))

    def dispersed_columns(self) -> list[str]:
        """Columns of ``cases.parquet`` of the dispersed inputs, in the file's order."""
        return [spec["column"] for spec in self.data.get("dispersions", {}).values()]


def _fail(path: Path, field: str, expected: str, got: Any) -> InputError:
    return InputError(f"{path}: {field}: expected {expected}, got {got!r}")


def _check_dispersions(path: Path, dispersions: Any) -> None:
    if not isinstance(dispersions, Mapping):
        raise _fail(path, "dispersions", "a mapping of input name to distribution", dispersions)
    for name, spec in dispersions.items():
        column = spec.get("column") if isinstance(spec, Mapping) else None
        if not isinstance(column, str) or not column:
            raise _fail(path, f"dispersions.{name}.column", "the column name in cases.parquet", column)


def read_experiment_record(out_dir: str | os.PathLike) -> ExperimentRecord:
    """Read and check ``DIR/experiment.json``.

    Parameters
    ----------
    out_dir : path
        The output folder DIR.

    Returns
    -------
    ExperimentRecord

    Raises
    ------
    InputError
        The file is missing or not a JSON object, or ``name``, ``sampling.seed`` or a
        ``dispersions`` column is missing or invalid (the message names file and field).
    """
    path = require_upstream(Path(out_dir) / EXPERIMENT_FILE, "sample")
    data = read_json_object(path)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise _fail(path, "name", "a non-empty string", name)
    sampling = data.get("sampling")
    if not isinstance(sampling, Mapping) or "seed" not in sampling:
        raise InputError(f"{path}: sampling.seed: missing (expected an integer >= 0)")
    seed = sampling["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _fail(path, "sampling.seed", "an integer >= 0", seed)
    if "dispersions" in data:
        _check_dispersions(path, data["dispersions"])
    return ExperimentRecord(path=path, name=name, seed=seed, data=MappingProxyType(data))
