"""Why a case is ``invalid_input``: which input, which bound; and the opening limit of
C_R / C_D, below which a canopy cannot stay open (the reason of a collapse).

The compiled kernel (:func:`pipeline.model.kernel._validate`) gives a case only a status
code; :func:`invalid_input_reasons` states, for the rows of a parameter matrix, the
first of its checks that fails, in the kernel's order (tested to agree with it case by
case). Where the kernel would run the case the reason is "".
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.model import kernel as _k

__all__ = ["invalid_input_reasons", "opening_limit"]


def _checks(p: np.ndarray) -> list[tuple[np.ndarray, str, int | None]]:
    """(row is invalid, reason, slot of the value shown or None) of each check of the
    kernel's _validate, in its order."""
    def col(slot: int) -> np.ndarray:
        return p[:, slot]

    k_t, k_p, k_c, r0 = col(_k.P_K_T), col(_k.P_K_P), col(_k.P_K_C), col(_k.P_R0)
    c_d, c_r, b_x, b_r = col(_k.P_C_D), col(_k.P_C_R), col(_k.P_B_X), col(_k.P_B_R)
    with np.errstate(invalid="ignore"):
        return [
            (np.isnan(p[:, :_k.N_BASE_PARAMS]).any(axis=1), "an input is NaN", None),
            (~((0.0 < r0) & (r0 < 1.0)), "r0 must lie in (0, 1)", _k.P_R0),
            ((k_p < 0.0) | ~np.isfinite(k_p), "k_p must be finite and >= 0", _k.P_K_P),
            (k_c < 0.0, "k_c must be >= 0", _k.P_K_C),
            (k_c > k_p, "k_c must not exceed k_p", _k.P_K_C),
            (k_t < k_p, "k_t must be at least k_p", _k.P_K_T),
            (k_t <= k_c, "k_t must exceed k_c", _k.P_K_T),
            (c_d < 0.0, "c_d must be >= 0", _k.P_C_D),
            (c_r < 0.0, "c_r must be >= 0", _k.P_C_R),
            (b_x < 0.0, "b_x must be >= 0", _k.P_B_X),
            (b_r < 0.0, "b_r must be >= 0", _k.P_B_R),
            (~np.isfinite(c_d) | ~np.isfinite(c_r), "c_d and c_r must be finite", None),
            (~np.isfinite(b_x) | ~np.isfinite(b_r), "b_x and b_r must be finite", None),
            ((k_c == 0.0) & (b_x == 0.0) & (b_r == 0.0),
             "k_c, b_x and b_r are all 0: a canopy without inertia", None),
            (~(col(_k.P_FROUDE) > 0.0), "froude must be > 0", _k.P_FROUDE),
            (~(np.abs(col(_k.P_GAMMA0)) < 0.5 * math.pi), "|gamma0| must be below pi/2 [rad]", _k.P_GAMMA0),
            (~(col(_k.P_DXDT0) > 0.0), "dxdt0 must be > 0", _k.P_DXDT0),
            (~np.isfinite(col(_k.P_DRDT0)), "drdt0 must be finite", _k.P_DRDT0),
            (~(col(_k.P_RTOL) > 0.0), "rtol must be > 0", _k.P_RTOL),
            (~(col(_k.P_ATOL) > 0.0), "atol must be > 0", _k.P_ATOL),
            (~(col(_k.P_T_MAX) > 0.0), "t_max must be > 0", _k.P_T_MAX),
            (~(col(_k.P_MAX_STEPS) >= 1.0), "max_steps must be >= 1", _k.P_MAX_STEPS),
            (~((0.0 <= col(_k.P_R_COLLAPSE)) & (col(_k.P_R_COLLAPSE) < r0)),
             "collapse_fraction must lie in [0, 1)", None),
            (~((0.0 <= col(_k.P_U_STALL)) & (col(_k.P_U_STALL) < col(_k.P_DXDT0))),
             "stall_velocity_ratio must lie in [0, dxdt0)", _k.P_U_STALL),
            (~((col(_k.P_X0) > 0.0) & np.isfinite(col(_k.P_X0))), "x0 must be finite and > 0", _k.P_X0),
            ((col(_k.P_MODE) != _k.MODE_PAPER) & (col(_k.P_MODE) != _k.MODE_CONTINUED), "unknown mode", None),
            (~((col(_k.P_POST_INFLATION) >= 0.0) & np.isfinite(col(_k.P_POST_INFLATION))),
             "post_inflation must be finite and >= 0", _k.P_POST_INFLATION),
            *_reefing_checks(p),
        ]


def _reefing_checks(p: np.ndarray) -> list[tuple[np.ndarray, str, int | None]]:
    """The kernel's checks of the reefed stages, stage by stage in its order: given as
    1..n, radii ascending in (collapse radius, 1], a release time for each."""
    checks = []
    below = np.maximum(p[:, _k.P_R_COLLAPSE], 0.0)
    ended = np.zeros(p.shape[0], dtype=bool)
    for i in range(1, _k.REEFED_STAGES + 1):
        radius, release = p[:, _k.P_REEF_RADIUS + i - 1], p[:, _k.P_DISREEF + i - 1]
        given = ~np.isnan(radius)
        lower = ("collapse_fraction r0 (a stage held there would collapse at once)" if i == 1
                 else f"reef_radius_{i - 1} (the radii ascend)")
        checks += [
            (given & ended, f"reef_radius_{i} is given without reef_radius_{i - 1} (the stages given are 1..n)",
             _k.P_REEF_RADIUS + i - 1),
            (given & ~(below < radius), f"reef_radius_{i} must exceed {lower}",
             _k.P_REEF_RADIUS + i - 1),
            (given & ~(radius <= 1.0), f"reef_radius_{i} must be at most 1", _k.P_REEF_RADIUS + i - 1),
            (given & np.isnan(release), f"disreef_t_star_{i} must not be NaN for a stage that is given",
             None),
        ]
        ended |= ~given
        below = np.where(given, radius, below)
    return checks


def invalid_input_reasons(params: np.ndarray) -> np.ndarray:
    """The reason each row of a parameter matrix is ``invalid_input``, "" where it is not.

    Parameters
    ----------
    params : float64 (n, N_PARAMS), the kernel's parameter matrix
        (:func:`pipeline.model.api.batch_parameters`).

    Returns
    -------
    numpy.ndarray of str (object), shape (n,): the first failed check of the kernel's
    input validation, naming the input, its bound and its value (``"r0 must lie in
    (0, 1), got 1.5"``); "" for a valid row.
    """
    p = np.atleast_2d(np.asarray(params, dtype=float))
    reasons = np.full(p.shape[0], "", dtype=object)
    undecided = np.ones(p.shape[0], dtype=bool)
    for failed, reason, slot in _checks(p):
        hit = undecided & failed
        for row in np.flatnonzero(hit):
            reasons[row] = reason if slot is None else f"{reason}, got {p[row, slot]:.4g}"
        undecided &= ~hit
    return reasons


def opening_limit(x0: np.ndarray | float) -> np.ndarray:
    """The C_R / C_D below which the canopy cannot stay open [-]: 1 / (2 cos theta) at
    full inflation (Eq. 9 at steady state, no radial motion [1]), with sin theta =
    1 / (x0 - pi / 2) (r_c = 1 on the ray a = x0 - pi r_c / 2); 0.538 for the paper's
    x0 = 1.5 / 0.35. NaN where the cone-sphere does not exist at full inflation."""
    with np.errstate(invalid="ignore", divide="ignore"):
        sin_theta = 1.0 / (np.asarray(x0, dtype=float) - 0.5 * math.pi)
        return np.where((sin_theta > 0.0) & (sin_theta < 1.0), 0.5 / np.sqrt(1.0 - sin_theta**2), np.nan)
