"""Deployment physics: the standard atmosphere and the conditions at the start of inflation.

- :mod:`pipeline.physics.atmosphere`: US 1976 density, speed of sound, temperature, pressure.
- :mod:`pipeline.physics.conditions`: V_0, q_0, R_p, S_p, the mass ratios, Fr, x0, C_D, C_R:
  from an engineering-unit case to the dimensionless inputs of the inflation model.
- :mod:`pipeline.physics.dimensional`: the model's dimensionless results back in seconds,
  newtons, metres.
- :mod:`pipeline.physics.reefing`: reefed stages (drag-area ratio of a reefing ratio, the
  reefed radius, the reefing line's tension); no stage uses it yet.
"""

from pipeline.physics.atmosphere import ALTITUDE_RANGE_M, atmosphere
from pipeline.physics.conditions import (
    G0,
    deployment_conditions,
    dimensionless_inputs,
    froude_number,
    mass_ratio,
)
from pipeline.physics.dimensional import (
    DIMENSIONAL_INPUTS,
    DIMENSIONAL_RESULTS,
    dimensional_results,
    force_scale,
)

__all__ = [
    "ALTITUDE_RANGE_M",
    "DIMENSIONAL_INPUTS",
    "DIMENSIONAL_RESULTS",
    "G0",
    "atmosphere",
    "deployment_conditions",
    "dimensional_results",
    "dimensionless_inputs",
    "force_scale",
    "froude_number",
    "mass_ratio",
]
