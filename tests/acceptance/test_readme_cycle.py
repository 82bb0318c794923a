"""Every command block (```sh) of README.md and experiments/README.md, run as written in
a clean clone after its first ``dvc repro`` (tests/acceptance/conftest.py): the variant
and the way back to the baseline, the one opening and the quick look, the sample command.

The quickstart's block is the exception, and is held elsewhere: its install is what
``.ci/run`` runs (tests/integration/test_readme.py), its ``dvc repro`` is the clean
clone's own, and its test command is the one that runs this file.
"""

from __future__ import annotations

import hashlib
import re
import subprocess
from pathlib import Path

import pandas as pd
import pytest
import yaml

from tests.acceptance.conftest import NAME, dvc_env, run_dvc

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def command_blocks(path: Path) -> dict[str, list[str]]:
    """The ```sh blocks of a Markdown file, by the heading above each: its command lines."""
    blocks: dict[str, list[str]] = {}
    heading = ""
    text = path.read_text()
    for match in re.finditer(r"^(#+ [^\n]*)$|^```sh\n(.*?)^```", text, re.M | re.S):
        if match.group(1):
            heading = match.group(1).lstrip("# ").strip()
        else:
            lines = [line for line in match.group(2).splitlines() if line.strip()]
            blocks.setdefault(heading, []).extend(lines)
    return blocks


def _shell(repo: Path, command: str) -> subprocess.CompletedProcess:
    proc = subprocess.run(["bash", "-c", command], cwd=repo, env=dvc_env(), capture_output=True, text=True)
    assert proc.returncode == 0, f"`{command}` failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def _digest(path: Path) -> str:
    if path.is_dir():
        return hashlib.sha256(b"".join(_digest(p).encode() for p in sorted(path.rglob("*")) if p.is_file())).hexdigest()
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _state(repo: Path) -> dict[str, str]:
    """What a user reads of the default experiment: the files, by their bytes."""
    out = repo / "outputs" / NAME
    names = ["cases.parquet", "results", "envelope.json", "metrics.json", "report.md", f"{NAME}.rrd",
             "recording.json"]
    state = {name: _digest(out / name) for name in names}
    state["experiment file"] = _digest(repo / "experiments" / f"{NAME}.yaml")
    state["dvc.lock"] = _digest(repo / "dvc.lock")
    return state


def test_the_readme_blocks_are_the_ones_this_file_runs():
    readme = command_blocks(ROOT / "README.md")
    assert set(readme) == {"Quickstart", "One opening, and a quick look",
                           "Changing an input: a variant and the way back"}, sorted(readme)
    assert set(command_blocks(ROOT / "experiments" / "README.md")) == {"Experiments"}


def test_a_variant_and_the_way_back_as_the_readme_writes_them(clean_clone):
    repo = clean_clone.path
    lines = command_blocks(ROOT / "README.md")["Changing an input: a variant and the way back"]
    save, run, diff, show, back = lines
    assert run.startswith("dvc exp run ") and back == "dvc exp apply baseline"
    variant = re.search(r"-n (\S+)", run).group(1)
    field, value = re.search(rf"experiments/{NAME}\.yaml:([\w.]+)=(\S+)'", run).groups()
    baseline = _state(repo)
    baseline_results = pd.read_parquet(repo / "outputs" / NAME / "results")

    _shell(repo, save)
    _shell(repo, run)
    # the workspace holds the variant: its file as -S wrote it, and every output of it
    node = yaml.safe_load((repo / "experiments" / f"{NAME}.yaml").read_text())
    for key in field.split("."):
        node = node[key]
    assert node == pytest.approx(float(value))
    cases = pd.read_parquet(repo / "outputs" / NAME / "cases.parquet")
    assert field == "forebody.mass_kg" and (cases["forebody_mass_kg"] == float(value)).all()
    varied = _state(repo)
    for name in ("results", "metrics.json", "report.md", f"{NAME}.rrd", "recording.json"):
        assert varied[name] != baseline[name], f"{name}: still the baseline's in {variant}"
    results = pd.read_parquet(repo / "outputs" / NAME / "results")
    assert not results["peak_force_N"].equals(baseline_results["peak_force_N"])

    compared = _shell(repo, diff).stdout
    changed = [line for line in compared.splitlines()[1:] if line.strip()]
    assert any("design_load_N" in line for line in changed), compared
    # only what runs are compared by: the headline metrics and the validation figures
    assert all(re.match(rf"(outputs/{NAME}/metrics\.json|metrics/validation\.json)\s", line)
               for line in changed), compared
    assert len(changed) <= 40, compared

    table = _shell(repo, show).stdout
    assert variant in table and "baseline" in table and "design_load_N" in table

    _shell(repo, back)
    restored = _state(repo)
    assert restored == baseline, {k: (baseline[k], restored[k]) for k in restored if restored[k] != baseline[k]}
    assert "up to date" in run_dvc(repo, "status").stdout


def test_one_opening_and_a_quick_look_as_the_readme_writes_them(clean_clone):
    """The ``case`` and ``quick`` commands, on the clean clone's evidence."""
    repo = clean_clone.path
    case, quick = command_blocks(ROOT / "README.md")["One opening, and a quick look"]
    printed = _shell(repo, case).stdout
    assert re.search(r"\bN\b", printed) and re.search(r"\bg\b", printed), printed
    _shell(repo, quick)
    folder = Path(re.search(r"--out (\S+)", quick).group(1))
    report = (repo / folder / "report.md").read_text()
    assert "quick look: no design load" in report.splitlines()[0].lower(), report[:200]
    assert "quick/" in subprocess.run(["git", "check-ignore", "-v", str(folder / "report.md")], cwd=repo,
                                      capture_output=True, text=True).stdout


def test_the_experiments_readme_commands_as_written(clean_clone):
    repo = clean_clone.path
    for command in command_blocks(ROOT / "experiments" / "README.md")["Experiments"]:
        _shell(repo, command)
    out = Path(re.search(r"--out (\S+)", command).group(1))
    assert (repo / out / "cases.parquet").is_file() and (repo / out / "experiment.json").is_file()
