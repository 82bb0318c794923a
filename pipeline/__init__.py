"""Parachute opening-load analysis on the dynamic inflation model of [1].

Sub-packages, cut by domain:

- :mod:`pipeline.model`: the inflation model (Eqs. 7-10 of [1]) and its integrator.
- :mod:`pipeline.testdata`: the paper's Table 1 and user test data.
- :mod:`pipeline.stages`: the command-line stages that ``dvc repro`` runs.

:func:`opening_load` (:mod:`pipeline.montecarlo.opening`) is one deterministic opening in
engineering units, imported on first use.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", Journal of Aircraft, 1974.
"""

from typing import Any

__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    """``opening_load``, imported on first use (PEP 562): ``import pipeline`` loads no numba."""
    if name == "opening_load":
        from pipeline.montecarlo.opening import opening_load

        return opening_load
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
