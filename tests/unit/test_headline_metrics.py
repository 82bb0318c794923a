"""DIR/metrics.json, what DVC compares across runs: a selection of envelope.json whose
percentiles are those of the results themselves, and nothing else."""

import numpy as np
import pytest

from pipeline.outputs.metrics import PERCENTILES, QUANTITIES, headline_metrics
from tests.fixtures_envelope import write_envelope_fixture


def _leaves(tree, path=()):
    if isinstance(tree, dict):
        for key, value in tree.items():
            yield from _leaves(value, (*path, key))
    else:
        yield path, tree


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return write_envelope_fixture(tmp_path_factory.mktemp("metrics") / "fixture", n=3000, seed=3)


def test_each_value_is_envelope_json_s_at_the_same_path(folder):
    envelope = folder["envelope"]
    selected = headline_metrics(envelope)
    for path, value in _leaves(selected):
        node = envelope
        for key in path:
            node = node[key]
        assert node == value, path
    assert selected["design_load_N"] == envelope["design_load_N"]


def test_the_percentiles_are_the_inflated_cases_percentiles(folder):
    results = folder["results"]
    ok = results.loc[results["status"] == "inflated", "peak_force_N"].to_numpy()
    selected = headline_metrics(folder["envelope"])
    for p in PERCENTILES:
        key = f"p{p:g}".replace(".", "_")
        assert selected["peak_force_N"][key] == pytest.approx(np.percentile(ok, p), rel=1e-12)
    assert selected["peak_force_N"]["n_failed"] == int((results["status"] != "inflated").sum())


def test_it_is_small_beside_envelope_json(folder):
    envelope, selected = folder["envelope"], headline_metrics(folder["envelope"])
    assert len(list(_leaves(selected))) <= 40 < len(list(_leaves(envelope)))
    assert set(selected) <= {*QUANTITIES, "design_load_N", "design_load_model_only_N", "design_load_inflated_only_N",
                             "design_load_fx", "n_cases", "fraction_outside_data_range", "plausibility"}
