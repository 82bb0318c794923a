"""Handbook and empirical estimates of opening loads, beside the inflation model (a
cross-check, never its answer):

- :mod:`pipeline.handbook.knacke`: Knacke's F = C_x X_1 q C_D S, with the force-reduction
  factor X_1 from the mass ratio R_m = rho (C_D S)^(3/2) / m (Pflanz's integration);
- :mod:`pipeline.handbook.staged_drag_area`: the staged drag-area growth (a cross-check of
  reefed stages).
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
