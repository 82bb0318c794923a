"""Reading params.yaml, with errors that name the file and the key."""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import InputError


def load_params(path: str | Path, section: str, required: Iterable[str] = (),
                missing_ok: bool = False) -> dict[str, Any]:
    """The ``section`` mapping of a YAML parameters file; refuses missing keys. With
    ``missing_ok``, an absent section reads as empty (its defaults apply)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise InputError(f"{path}: parameters file not found") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if missing_ok and isinstance(data, dict) and data.get(section) is None:
        return {}
    if not isinstance(data, dict) or not isinstance(data.get(section), dict):
        raise InputError(f"{path}: section {section!r}: expected a mapping")
    params = data[section]
    for key in required:
        if key not in params:
            raise InputError(f"{path}: {section}.{key}: required parameter missing")
    return params


def settings_from_params(cls: type, params: dict[str, Any], section: str, origin: str = "params") -> Any:
    """An instance of the dataclass ``cls`` from a params section, each value coerced to
    its field's annotated type (str, int, float, ``float | None``, ``tuple[float, ...]``,
    ``tuple[float, float]``); an unknown key, a value of the wrong kind or a missing key
    of a field without a default (a setting whose one home is the params file) raises
    InputError naming ``origin: section.key``. Range checks stay with the caller."""
    hints = typing.get_type_hints(cls)
    known = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(params) - set(known))
    if unknown:
        raise InputError(f"{origin}: {section}.{unknown[0]}: unknown key; known: {', '.join(sorted(known))}")
    missing = [name for name in required_settings(cls) if name not in params]
    if missing:
        raise InputError(f"{origin}: {section}.{missing[0]}: required parameter missing")
    values: dict[str, Any] = {}
    for key, value in params.items():
        try:
            values[key] = _coerce(value, hints[key])
        except (TypeError, ValueError):
            raise InputError(f"{origin}: {section}.{key}: bad value {value!r}") from None
    return cls(**values)


def required_settings(cls: type) -> tuple[str, ...]:
    """The fields of the settings dataclass ``cls`` without a default: those the params
    file must give (their one home)."""
    return tuple(f.name for f in dataclasses.fields(cls)
                 if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING)


def _coerce(value: Any, hint: Any) -> Any:
    args = typing.get_args(hint)
    if type(None) in args:  # float | None
        inner = next(a for a in args if a is not type(None))
        return None if value is None else _coerce(value, inner)
    if typing.get_origin(hint) is tuple:
        items = tuple(_coerce(v, args[0]) for v in value)
        if Ellipsis not in args and len(items) != len(args):
            raise ValueError(f"expected {len(args)} values")
        return items
    if hint is int:
        if isinstance(value, bool) or int(value) != value:
            raise ValueError("expected an integer")
        return int(value)
    if hint is str:
        if not isinstance(value, str):
            raise TypeError("expected text")
        return value
    if isinstance(value, bool):
        raise TypeError("expected a number")
    return float(value)
