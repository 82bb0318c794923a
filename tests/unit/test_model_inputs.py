"""The table of the model's inputs, defaults and results: one table, read by the api,
importable without numba."""

import inspect
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import pipeline.model
from pipeline.errors import InputError
from pipeline.model import api, inputs
from pipeline.model import kernel as k


def test_inflate_signature_defaults_are_the_table():
    parameters = inspect.signature(api.inflate).parameters
    for name, default in inputs.INPUT_DEFAULTS.items():
        expected = default if isinstance(default, float) else None
        if default is None:  # required: positional, no default
            assert parameters[name].default is inspect.Parameter.empty, name
        else:
            assert parameters[name].default == expected, name
    for name, default in inputs.NUMERICS_DEFAULTS.items():
        assert parameters[name].default == default, name
    for name, default in inputs.REEFING_INPUT_DEFAULTS.items():  # no stage: NaN radius, inf release
        assert parameters[name].default == default or (math.isnan(default)
                                                        and math.isnan(parameters[name].default)), name
    table = {*inputs.INPUT_DEFAULTS, *inputs.NUMERICS_DEFAULTS, *inputs.REEFING_INPUTS, "history"}
    named = {n for n, p in parameters.items() if p.kind is not inspect.Parameter.VAR_KEYWORD}
    assert named == table  # anything else reaches **unknown, which is refused


def test_proportional_defaults_are_the_papers():
    # k_c = k_p / 2 and c_r = 0.77 c_d [1]
    assert inputs.INPUT_DEFAULTS["k_c"] == inputs.Proportional(0.5, "k_p")
    assert inputs.INPUT_DEFAULTS["c_r"] == inputs.Proportional(0.77, "c_d")
    done = inputs.complete_inputs({"k_t": 3.0, "k_p": 2.0, "c_d": 1.0})
    assert done["k_c"] == 1.0 and done["c_r"] == 0.77 and done["x0"] == 1.5 / 0.35
    arrays = inputs.complete_inputs({"k_t": np.array([3.0, 4.0]), "k_p": np.array([2.0, 3.0])})
    np.testing.assert_array_equal(arrays["k_c"], [1.0, 1.5])
    with pytest.raises(KeyError, match="k_p"):
        inputs.complete_inputs({"k_t": 3.0})


def test_model_inputs_are_the_first_inputs_of_the_table():
    # a case's model columns are inflate's leading arguments, in its order: the rest
    # (initial rates, numerics) are not case columns
    signature = list(inspect.signature(api.inflate).parameters)
    assert list(inputs.MODEL_INPUTS) == signature[:len(inputs.MODEL_INPUTS)]
    assert signature[len(inputs.MODEL_INPUTS)] == "dxdt0"
    assert set(inputs.MODEL_INPUT_UNITS) == set(inputs.MODEL_INPUTS)
    assert list(inputs.INPUT_DEFAULTS)[:len(inputs.MODEL_INPUTS)] == list(inputs.MODEL_INPUTS)
    assert set(inputs.NUMERICS_INPUTS) <= set(inputs.NUMERICS_DEFAULTS)


def test_batch_defaults_equal_single_case_defaults():
    got = api.inflate_batch(pd.DataFrame({"k_t": [20.0], "k_p": [2.0]}))
    single = api.inflate(20.0, 2.0)
    assert got["t_inflation"].iloc[0] == single.t_inflation
    assert got["fx_max"].iloc[0] == single.fx_max
    row = api.batch_parameters(pd.DataFrame({"k_t": [20.0], "k_p": [2.0]}))[0]
    assert row[k.P_K_C] == 1.0 and row[k.P_C_R] == 0.77 * 1.1
    assert row[k.P_R_COLLAPSE] == 0.5 * 0.25 and row[k.P_MAX_STEPS] == 100_000


def test_batch_refuses_an_unknown_setting():
    with pytest.raises(InputError, match="'rtl'.*did you mean 'rtol'"):
        api.inflate_batch(pd.DataFrame({"k_t": [math.inf], "k_p": [1.0]}), rtl=1e-6)


def test_a_misspelled_column_or_argument_is_refused_not_defaulted():
    # C_R would otherwise be ignored, and the case run with the default c_r = 0.77 c_d
    cases = pd.DataFrame({"k_t": [20.0], "k_p": [2.0], "C_R": [0.5]})
    with pytest.raises(InputError, match="column 'C_R'.*did you mean 'c_r'"):
        api.inflate_batch(cases)
    with pytest.raises(InputError, match="column 'C_R'"):
        api.batch_parameters(cases)
    with pytest.raises(InputError, match="argument 'C_R'.*did you mean 'c_r'"):
        api.inflate(20.0, 2.0, C_R=0.5)
    with pytest.raises(InputError, match="'zzz'.*expected one of"):
        api.inflate(20.0, 2.0, zzz=1.0)


def test_invalid_input_says_which_input_which_bound_and_its_value():
    assert api.inflate(20.0, 2.0).status_reason == ""
    assert api.inflate(math.inf, 1.0, r0=1.5).status_reason == "r0 must lie in (0, 1), got 1.5"
    assert api.inflate(0.4, 1.0).status_reason == "k_t must be at least k_p, got 0.4"
    assert api.inflate(10.0, 1.0, k_c=2.0).status_reason == "k_c must not exceed k_p, got 2"
    assert api.inflate(10.0, 1.0, c_r=-0.1).status_reason == "c_r must be >= 0, got -0.1"
    batch = api.inflate_batch(pd.DataFrame({"k_t": [20.0, 20.0, math.nan], "k_p": [2.0, -1.0, 1.0]}))
    assert list(batch["status_reason"]) == ["", "k_p must be finite and >= 0, got -1", "an input is NaN"]


def test_a_collapse_says_c_r_over_c_d_against_the_opening_limit():
    # Steady state at full inflation needs C_R / C_D >= 1 / (2 cos theta), sin theta =
    # 1 / (x0 - pi/2): 0.538 at the paper's x0 = 1.5 / 0.35 (MODEL.md, Eq. 9)
    x0 = 1.5 / 0.35
    limit = 1.0 / (2.0 * math.cos(math.asin(1.0 / (x0 - math.pi / 2))))
    assert limit == pytest.approx(0.538, abs=5e-4)
    result = api.inflate(math.inf, 1.0, c_d=1.1, c_r=0.45 * 1.1, x0=x0)
    assert result.status == "collapsed"
    assert result.status_reason.startswith(f"c_r_over_c_d 0.45 below the opening limit {limit:.3g}")


def test_the_reasons_agree_with_the_kernel_case_by_case():
    # every input pushed past a bound now and then: an invalid_input reason exactly where
    # the kernel says invalid_input, a reason for every other status but inflated
    rng = np.random.default_rng(5)
    n = 400
    cases = pd.DataFrame({
        "k_t": rng.choice([math.inf, 50.0, 1.0, 0.2], n), "k_p": rng.choice([2.0, 0.5, -1.0, 0.0], n),
        "k_c": rng.choice([0.0, 0.2, 3.0], n), "c_d": rng.choice([1.1, -0.1, math.inf], n, p=[0.8, 0.1, 0.1]),
        "c_r": rng.choice([0.8, -0.2], n, p=[0.9, 0.1]), "b_x": rng.choice([0.0, 0.5, -1.0], n, p=[0.3, 0.6, 0.1]),
        "b_r": rng.choice([0.0, 1.0], n), "froude": rng.choice([100.0, 0.0, math.inf], n, p=[0.8, 0.1, 0.1]),
        "x0": rng.choice([4.3, 2.0, -1.0], n, p=[0.8, 0.1, 0.1]), "r0": rng.choice([0.25, 0.0, 1.2], n, p=[0.8, 0.1, 0.1]),
        "gamma0": rng.choice([0.0, 2.0], n, p=[0.9, 0.1]), "rtol": rng.choice([1e-8, 0.0], n, p=[0.9, 0.1]),
        "max_steps": rng.choice([100_000, 0], n, p=[0.95, 0.05]),
    })
    got = api.inflate_batch(cases)
    invalid = (got["status"] == "invalid_input").to_numpy()
    assert 0 < invalid.sum() < n
    checks = ("must", "an input is NaN", "unknown mode", "all 0")
    has_check = np.array([any(c in r for c in checks) for r in got["status_reason"]])
    np.testing.assert_array_equal(has_check, invalid)
    np.testing.assert_array_equal(got["status_reason"].to_numpy() != "", (got["status"] != "inflated").to_numpy())


def test_status_codes_index_the_status_names():
    # the results frame indexes the names by code: codes must be 0..n-1
    assert sorted(api.STATUS_NAMES) == list(range(len(api.STATUS_NAMES)))
    assert set(api.STATUS_NAMES.values()) == set(inputs.STATUS_MEANINGS)
    assert set(inputs.NOT_INTEGRATED) <= set(inputs.STATUS_MEANINGS)
    assert len(inputs.RESULT_COLUMNS) + len(inputs.REEFED_RESULT_COLUMNS) == k.N_OUT
    assert len(inputs.HISTORY_COLUMNS) == k.N_HIST


def test_every_name_of_the_package_is_importable():
    for name in pipeline.model.__all__:
        assert getattr(pipeline.model, name) is not None, name
    assert pipeline.model.inflate is api.inflate
    with pytest.raises(AttributeError):
        pipeline.model.no_such_name  # noqa: B018


@pytest.mark.parametrize("statement", ["import pipeline.model.inputs",
                                       "from pipeline.model import MODEL_INPUTS, STATUS_MEANINGS"])
def test_reading_the_table_does_not_load_numba(statement):
    script = f"import sys; {statement}; print('numba' in sys.modules, 'pipeline.model.api' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
