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

import importlib
from typing import Any

__version__ = "0.1.0"


def opening_load(**arguments: Any) -> Any:
    """One deterministic opening in engineering units: the keyword arguments and the
    result (``OpeningLoad``) of :func:`pipeline.montecarlo.opening.opening_load`, imported
    on first call, so that ``import pipeline`` loads no numba and no stage depends on it
    through the package."""
    return importlib.import_module("pipeline.montecarlo.opening").opening_load(**arguments)
