"""Statistics of Monte Carlo results: load envelopes, tolerance limits, sensitivity.

Pure functions over arrays (no file I/O):

- :mod:`pipeline.stats.order_statistics`: distribution-free tolerance limits (Wilks).
- :mod:`pipeline.stats.envelope`: summaries, parametric tolerance limits, percentile
  confidence intervals and their convergence with the number of cases.
- :mod:`pipeline.stats.sensitivity`: Spearman and partial rank correlation coefficients.
- :mod:`pipeline.stats.design_load`: the design load's statistic and the cases it needs.
- :mod:`pipeline.stats.status`: the successful cases' values and the count of every status.
- :mod:`pipeline.stats.keys`: the key grammar of a summary (``p99_865``, ``tl_99_865_90``).
- :mod:`pipeline.stats.quantile_bands`: mergeable fixed-bin histograms for percentile
  bands of force histories over any number of cases in bounded memory.
"""

#: Where each public name lives: a module is imported when one of its names is first
#: used (PEP 562), so that a caller of one module (the quantile bands of simulate, say)
#: does not pay for scipy.stats, which the envelope statistics import.
_HOMES: dict[str, str] = {
    "DESIGN_LOAD_BASIS": "pipeline.stats.design_load",
    "DESIGN_LOAD_CONFIDENCE": "pipeline.stats.design_load",
    "DESIGN_LOAD_CONTENT": "pipeline.stats.design_load",
    "DESIGN_LOAD_STATISTIC": "pipeline.stats.design_load",
    "QuantileBands": "pipeline.stats.quantile_bands",
    "bootstrap_percentile_ci": "pipeline.stats.envelope",
    "cases_required": "pipeline.stats.order_statistics",
    "confidence_of_rank": "pipeline.stats.order_statistics",
    "convergence": "pipeline.stats.envelope",
    "design_load_cases_required": "pipeline.stats.design_load",
    "lognormal_upper_tolerance_limit": "pipeline.stats.envelope",
    "normal_tolerance_factor": "pipeline.stats.envelope",
    "normal_upper_tolerance_limit": "pipeline.stats.envelope",
    "partial_rank_correlation": "pipeline.stats.sensitivity",
    "percentile_ci_order_statistics": "pipeline.stats.envelope",
    "spearman": "pipeline.stats.sensitivity",
    "split_by_status": "pipeline.stats.status",
    "summarize": "pipeline.stats.envelope",
    "tolerance_lower_index": "pipeline.stats.order_statistics",
    "tolerance_lower_limit": "pipeline.stats.order_statistics",
    "tolerance_upper_index": "pipeline.stats.order_statistics",
    "tolerance_upper_limit": "pipeline.stats.order_statistics",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        import importlib

        return getattr(importlib.import_module(_HOMES[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
