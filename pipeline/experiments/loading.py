"""Reading experiment files: a YAML loader that refuses duplicate keys, and
:func:`load_experiment` (read, validate, resolve the calibration)."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import InputError
from pipeline.experiments.schema import Experiment
from pipeline.experiments.validation import validate_experiment


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads 1e-8 as a float (YAML 1.1 wants 1.0e-8) and refuses
    duplicate keys (a repeated key would otherwise silently win)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
            |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
            |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
            |[-+]?\.(?:inf|Inf|INF)
            |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _construct_mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: set = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(path: str | os.PathLike) -> Any:
    """Parse a YAML file with the experiment loader; syntax errors become InputError."""
    text = Path(path).read_text()
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"{path}: not valid YAML: {problem}{where}") from None



def load_experiment(
    path: str | os.PathLike,
    calibration_path: str | os.PathLike | None = None,
    comparison_path: str | os.PathLike | None = None,
    model_form_path: str | os.PathLike | None = None,
) -> Experiment:
    """Read, validate and resolve an experiment file.

    Parameters
    ----------
    path : the experiment YAML.
    calibration_path : the calibration JSON used for ``c_r_over_c_d: calibration``.
    comparison_path : the compare stage's metrics JSON: the test data's input ranges
        (None: not checked, every case flagged with that reason).
    model_form_path : the compare stage's per-type evidence (``model_form.json``), read
        for a ``model_form`` section.

    Every path is the caller's (the stages know where metrics/ is); a file that is needed
    and absent, or None where one is needed, is refused in one line naming the stage
    that writes it (:func:`pipeline.errors.require_upstream`).

    Returns
    -------
    Experiment

    Raises
    ------
    InputError
        Any problem with the file, naming the file and the dotted field.
    FileNotFoundError
        The experiment file does not exist.
    """
    return validate_experiment(read_yaml(path), str(path), calibration_path, comparison_path, model_form_path)
