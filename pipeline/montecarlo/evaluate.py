"""The model on a table of cases (a DataFrame, or one array per column): its inputs picked
from the case columns, its results with case_id and their dimensional forms."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, TypeAlias

import numpy as np

from pipeline.model import api as model_api
from pipeline.model.results import status_reasons
from pipeline.model.inputs import (
    DEFAULT_MODE,
    DEFAULT_POST_INFLATION,
    MODEL_INPUTS,
    NUMERICS_INPUTS,
    REEFED_RESULT_COLUMNS,
    REEFING_INPUTS,
)
from pipeline.physics.dimensional import dimensional_columns
from pipeline.physics.load_factors import load_factor_columns
from pipeline.physics.model_form import MODEL_FORM_INPUTS, case_factor, model_form_columns

if TYPE_CHECKING:  # simulate reads and writes columns: pandas (0.2 s) only for DataFrames
    import pandas as pd

#: A table of cases or results: a DataFrame, or column name -> one array of values per row.
Columns: TypeAlias = "pd.DataFrame | Mapping[str, np.ndarray]"
#: Results with their text columns (the statuses) as :class:`pipeline.model.labels.Labels`.
LabelledColumns = dict[str, np.ndarray | model_api.Labels]

#: The results that the model-form factors scale.
MODEL_FORM_LOADS = ("peak_force_N", "inflation_time_s")


#: The case columns that the model reads where present: its inputs, the numerics, and a
#: reefed experiment's stages (absent: no stage).
MODEL_CASE_COLUMNS: tuple[str, ...] = (*MODEL_INPUTS, *NUMERICS_INPUTS, *REEFING_INPUTS)


def model_frame(cases: pd.DataFrame) -> pd.DataFrame:
    """The columns of ``cases`` that the model reads (:data:`MODEL_CASE_COLUMNS`)."""
    return cases[[c for c in MODEL_CASE_COLUMNS if c in cases.columns]]


def model_columns(cases: Columns) -> dict[str, np.ndarray]:
    """The columns of ``cases`` that the model reads (:func:`model_frame`), as arrays."""
    return {c: np.asarray(cases[c]) for c in MODEL_CASE_COLUMNS if c in cases}


def simulate_cases(cases: pd.DataFrame, mode: str = DEFAULT_MODE,
                   post_inflation: float = DEFAULT_POST_INFLATION) -> pd.DataFrame:
    """The model's results, with case_id and dimensional results, for a frame of cases
    (columns as read by :func:`pipeline.montecarlo.store.read_case_columns`), in the model's
    ``mode`` ("paper" or "continued", :data:`pipeline.model.inputs.MODES`) with the held
    phase ``post_inflation`` t_i* long [-] in the continued mode."""
    import pandas as pd

    return pd.DataFrame(simulate_case_columns(cases, mode, post_inflation))


def simulate_case_columns(cases: Columns, mode: str = DEFAULT_MODE,
                          post_inflation: float = DEFAULT_POST_INFLATION) -> dict[str, np.ndarray]:
    """:func:`simulate_cases` on a table of cases, its results as one array per column."""
    params = model_api.batch_parameters(model_columns(cases), mode=mode,
                                        post_inflation=post_inflation)
    return case_result_columns(cases, *model_api.run_kernel(params), params)


def case_result_columns(cases: Columns, out: np.ndarray, status: np.ndarray,
                        params: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The results of ``cases`` from the kernel's results and status codes (row by row,
    :func:`pipeline.model.api.run_kernel`), one array per column: case_id, status,
    status_reason (:func:`pipeline.model.results.status_reasons`, from the kernel's
    parameter matrix ``params``, built from the cases when None), the model's results (a
    reefed experiment's stage columns only for cases with the stage inputs), their dimensional forms and the model-form factors applied to the
    loads (:func:`pipeline.physics.model_form.model_form_columns`), and the loads' opening
    and payload load factors (:func:`pipeline.physics.load_factors.load_factor_columns`)."""
    return model_api.as_text(case_result_labels(cases, out, status, params))


def case_result_labels(cases: Columns, out: np.ndarray, status: np.ndarray,
                       params: np.ndarray | None = None) -> LabelledColumns:
    """:func:`case_result_columns` with the statuses as :class:`pipeline.model.labels.Labels`
    (written to Parquet without a Python string per case)."""
    if params is None:
        params = model_api.batch_parameters(model_columns(cases))
    labelled = model_api.result_label_columns(out, status)
    if not any(name in cases for name in REEFING_INPUTS):  # an unreefed experiment's results stay as they were
        labelled = {name: values for name, values in labelled.items() if name not in REEFED_RESULT_COLUMNS}
    columns: LabelledColumns = {"case_id": np.asarray(cases["case_id"], dtype=np.int64),
                                "status": labelled.pop("status"),
                                "status_reason": status_reasons(params, status, out), **labelled}
    columns.update(dimensional_columns(columns, cases, columns["status"].equals("inflated")))
    n = len(columns["case_id"])
    factors = [case_factor(cases, name, n) for name in MODEL_FORM_INPUTS]
    columns.update(model_form_columns(*(columns[name] for name in MODEL_FORM_LOADS), *factors))
    columns.update(load_factor_columns(cases, columns["peak_force_N"], columns["peak_force_model_N"]))
    return columns
