"""A held-out test that repeats a calibrating one is shown but is no out-of-sample
evidence: the validate stage's coverage, width and ln-ratio statistics leave it out."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pipeline.analysis.validation_outputs import scheme_metrics, validation_metrics
from pipeline.experiments.model_form import SCHEMES


def _table(repeats: list[str]) -> pd.DataFrame:
    """Three force tests per scheme, measured 100 kN, predicted P99.865 of 150, 250 and 90 kN
    (the third above its P99.865) and nominal 80 kN."""
    rows = []
    for scheme in SCHEMES:
        for i, (upper, repeat) in enumerate(zip((150e3, 250e3, 90e3), repeats)):
            rows.append({"source": "t", "row": i + 1, "scheme": scheme, "prediction": "predicted",
                         "parachute_type": "disk_gap_band", "repeats_calibrating": repeat,
                         "peak_force_N": 100e3, "inflation_time_s": math.nan, "nominal_N": 80e3,
                         "nominal_time_s": math.nan, "nominal_status": "inflated",
                         "p99_865_N": upper, "p99_865_time_s": math.nan, "below_p99_865": 100e3 < upper,
                         "time_below_p99_865": False, "width_force": upper / 100e3, "width_time": math.nan,
                         "log_ratio_nominal": math.log(0.8), "log_ratio_nominal_time": math.nan})
    return pd.DataFrame(rows)


def test_a_repeat_of_a_calibrating_test_is_left_out_of_coverage_and_width():
    all_independent = scheme_metrics(_table(["", "", ""]), SCHEMES[0])["force"]
    assert all_independent["n"] == 3 and all_independent["coverage"]["n_below_p99_865"] == 2
    assert all_independent["width"]["median"] == 1.5
    one_repeat = scheme_metrics(_table(["", "", "table1 row 1"]), SCHEMES[0])["force"]
    # the repeated (uncovered, width 0.9) test no longer counts: 2 of 2 covered, median of 1.5 and 2.5
    assert one_repeat["n"] == 2 and one_repeat["coverage"]["n_below_p99_865"] == 2
    assert one_repeat["coverage"]["above_p99_865"] == []
    assert np.isclose(one_repeat["width"]["median"], 2.0)


def test_the_metrics_count_independent_tests_and_name_the_repeat():
    metrics = validation_metrics(_table(["", "table1 row 4", ""]), {})
    assert metrics["n"] == 3 and metrics["n_independent"] == 2
    assert metrics["repeats_calibrating"] == ["t row 2: table1 row 4"]
    assert metrics["n_log_ratio"] == 2
