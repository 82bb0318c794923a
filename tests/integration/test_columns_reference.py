"""docs/columns.md, the one reference of the output columns: equal to what the code
generates, and to the columns and units the stages actually write."""

import re
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from pipeline import columns, io
from pipeline.cli import main
from tests.fixtures_model_form import MODEL_FORM_FIXTURE

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs" / "columns.md"


def _tables(text: str) -> dict[str, dict[str, str]]:
    """File path -> {column: unit as printed} of the reference's Markdown."""
    out: dict[str, dict[str, str]] = {}
    current = None
    for line in text.splitlines():
        head = re.match(r"## `([^`]+)`", line)
        if head:
            current = out.setdefault(head.group(1), {})
        row = re.match(r"\| `([^`]+)` \| ([^|]+) \|", line)
        if row and current is not None:
            current[row.group(1)] = row.group(2).strip()
    return out


def _printed(unit: str) -> str:
    return "text" if unit == "" else unit


def test_the_file_is_what_the_code_generates():
    assert DOCS.read_text() == columns.column_reference(), \
        "docs/columns.md is stale: python -m pipeline.columns docs/columns.md"


def test_a_column_without_a_meaning_stops_the_generation(monkeypatch):
    from pipeline.montecarlo import store

    monkeypatch.setattr(store, "RESULT_UNITS", {**store.RESULT_UNITS, "brand_new_column_N": "N"})
    with pytest.raises(KeyError, match="brand_new_column_N"):
        columns.column_reference()


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A small sample and simulation of the default experiment, as the stages write them."""
    out = tmp_path_factory.mktemp("columns")
    assert main(["sample", "--experiment", str(ROOT / "experiments/default.yaml"), "--out", str(out),
                 "--n", "2048", "--calibration", str(out / "none.json"),
                 "--model-form", str(MODEL_FORM_FIXTURE)]) == 0
    pq.write_table(pq.read_table(out / "cases.parquet").slice(0, 64), out / "cases.parquet")
    settings = yaml.safe_load((ROOT / "params.yaml").read_text())  # every required setting, made small
    settings["simulate"].update(chunk_size=64, band_points=11, band_points_normalized=11, band_bins=50,
                                n_highest=1, n_random=1, history_points=11)
    params = out / "params.yaml"
    params.write_text(yaml.safe_dump(settings, sort_keys=False))
    assert main(["simulate", "--out", str(out), "--params", str(params)]) == 0
    return out


@pytest.mark.parametrize("written, documented", [
    ("cases.parquet", "outputs/E/cases.parquet"),
    ("results/part-00000.parquet", "outputs/E/results/part-*.parquet"),
    ("histories.parquet", "outputs/E/histories.parquet"),
])
def test_every_written_column_is_documented_with_its_unit(run, written, documented):
    reference = _tables(DOCS.read_text())[documented]
    units = io.read_parquet_metadata(run / written)["units"]
    missing = sorted(set(units) - set(reference))
    assert not missing, f"{written}: columns missing from docs/columns.md: {missing}"
    wrong = {c: (u, reference[c]) for c, u in units.items() if _printed(u) != reference[c]}
    assert not wrong, f"{written}: units that differ (written, documented): {wrong}"
