"""The shipped params.yaml for tests that change a few of its settings: every other
setting keeps its one home there (the stages' settings classes have no defaults of their
own for what params.yaml gives)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / "params.yaml"


def shipped(section: str) -> dict[str, Any]:
    """A section of the shipped params.yaml."""
    return dict(yaml.safe_load(PARAMS.read_text())[section])


def params_text(**sections: dict[str, Any]) -> str:
    """A params file: each named section the shipped one with the given keys replaced (a
    section params.yaml lacks, as given); ``simulate`` is always there, the Monte Carlo's
    settings that validate and sobol take too."""
    data = yaml.safe_load(PARAMS.read_text())
    out = {"simulate": dict(data["simulate"])}
    for name, overrides in sections.items():
        out[name] = {**(data.get(name) or {}), **overrides}
    return yaml.safe_dump(out, sort_keys=False)
