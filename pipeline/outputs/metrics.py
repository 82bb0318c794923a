"""The figures of a load envelope that a user compares across runs: ``DIR/metrics.json``.

``envelope.json`` holds some five hundred numbers (every quantity's intervals, limits,
ranks, the model-form record); DVC declares it a plain output. What ``dvc metrics diff``
and ``dvc exp show`` compare is this selection of it: the design loads, the percentiles
of the loads and of the inflation time, the load factors at the design load, and the
counts that say how far the numbers can be trusted. Nothing here computes a statistic:
each value is copied from ``envelope.json`` under the same key path.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.stats.keys import (
    DESIGN_LOAD_INFLATED_ONLY_KEY,
    DESIGN_LOAD_MODEL_ONLY_KEY,
    FRACTION_OUTSIDE_KEY,
    N_CASES_KEY,
    PLAUSIBILITY_KEY,
    STAGES_KEY,
    percentile_key,
)

#: Name of the file inside DIR (the envelope stage writes it beside envelope.json).
METRICS_FILE = "metrics.json"
#: Top-level keys copied as they are (absent ones are left out).
TOP_LEVEL_KEYS: tuple[str, ...] = ("design_load_N", DESIGN_LOAD_MODEL_ONLY_KEY, DESIGN_LOAD_INFLATED_ONLY_KEY,
                                   "design_load_fx", N_CASES_KEY, FRACTION_OUTSIDE_KEY)
#: Quantities whose percentiles are compared, and the percentiles [%].
QUANTITIES: tuple[str, ...] = ("peak_force_N", "peak_force_model_N", "fx_max", "inflation_time_s",
                               "opening_load_factor", "payload_load_factor")
PERCENTILES: tuple[float, ...] = (50.0, 99.0, 99.865)
#: Per quantity, besides the percentiles: the failed cases.
QUANTITY_KEYS: tuple[str, ...] = ("n_failed",)
#: Keys of ``plausibility``: the design load as C_x and as g on the payload.
PLAUSIBILITY_KEYS: tuple[str, ...] = ("design_opening_load_factor", "design_payload_load_factor")
#: A reefed experiment's stages (envelope.json's ``stages``): per stage its model-only
#: limit, and the percentiles of its peak force and line tension (``summary``).
STAGE_LOADS: tuple[str, ...] = ("peak_force", "line_tension")


def headline_metrics(envelope: Mapping[str, Any]) -> dict[str, Any]:
    """The selection of ``envelope.json`` that runs are compared by.

    Parameters
    ----------
    envelope : the content of ``envelope.json`` (:func:`pipeline.montecarlo.envelope.write_envelope`).

    Returns
    -------
    dict : the top-level keys of :data:`TOP_LEVEL_KEYS`; per quantity of
        :data:`QUANTITIES` its percentiles of :data:`PERCENTILES` and :data:`QUANTITY_KEYS`;
        ``plausibility`` with :data:`PLAUSIBILITY_KEYS`; for a reefed experiment ``stages``
        (per stage its ``design_load_model_only_N`` and the percentiles of
        :data:`STAGE_LOADS`); each under its key path in ``envelope.json``, absent keys left
        out.
    """
    selected: dict[str, Any] = {k: envelope[k] for k in TOP_LEVEL_KEYS if k in envelope}
    wanted = [percentile_key(p) for p in PERCENTILES] + list(QUANTITY_KEYS)
    for quantity in QUANTITIES:
        summary = envelope.get(quantity)
        if isinstance(summary, Mapping):
            values = {k: summary[k] for k in wanted if k in summary}
            if values:
                selected[quantity] = values
    plausibility = envelope.get(PLAUSIBILITY_KEY)
    if isinstance(plausibility, Mapping):
        selected[PLAUSIBILITY_KEY] = {k: plausibility[k] for k in PLAUSIBILITY_KEYS if k in plausibility}
    stages = envelope.get(STAGES_KEY)
    if isinstance(stages, Mapping):  # a reefed experiment only
        percentiles = [percentile_key(p) for p in PERCENTILES]
        selected[STAGES_KEY] = {
            label: {DESIGN_LOAD_MODEL_ONLY_KEY: entry.get(DESIGN_LOAD_MODEL_ONLY_KEY),
                    **{load: {"summary": {k: entry[load]["summary"][k] for k in percentiles
                                          if k in entry[load].get("summary", {})}}
                       for load in STAGE_LOADS if isinstance(entry.get(load), Mapping)}}
            for label, entry in stages.items()}
    return selected
