"""Handbook estimates of the opening load, as a cross-check of the model (never its answer).

- :mod:`pipeline.handbook.knacke`: Knacke's F = C_x X_1 q C_D S, with the force-reduction
  factor X_1 from the mass ratio R_m = rho (C_D S)^(3/2) / m (Pflanz's integration).
"""

from pipeline.handbook import knacke
from pipeline.handbook.knacke import (
    HANDBOOK_TYPES,
    HandbookType,
    ballistic_parameter,
    force_reduction_factor,
    handbook_opening_force,
    knacke_estimate,
    mass_ratio,
)

__all__ = list(knacke.__all__)
