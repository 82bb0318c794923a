"""Public interface of the inflation model: one case (:func:`inflate`) or a batch
(:func:`inflate_batch`).

All inputs and results are the dimensionless quantities of [1]:

- time t* = t V0 / R_p, lengths over R_p (x_f, r_c = R_c / R_p), velocities over V0;
- mass ratios k = 3 m / (4 rho pi R_p^3): ``k_t`` total system, ``k_p`` parachute,
  ``k_c`` canopy;
- force f_x = F_x / (q0 S_p), with q0 = rho V0^2 / 2 and S_p = pi R_p^2.

Symbols follow the paper in snake case. ``k_t = inf`` (the wind-tunnel rows of Table 1)
and ``froude = inf`` (no gravity) are exact limits, not large numbers. Names, defaults
and units of the inputs and results are those of :mod:`pipeline.model.inputs`.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from pipeline.model import inputs
from pipeline.model import kernel as _k
from pipeline.model.band_pass import FactoredBands, new_band_counts, run_kernel_bands
from pipeline.model.inputs import (
    CONTINUED_STATUS_MEANINGS,
    COUNT_COLUMNS,
    HISTORY_COLUMNS,
    INPUT_DEFAULTS,
    NUMERICS_DEFAULTS,
    NUMERICS_INPUTS,
    REEFING_INPUT_DEFAULTS,
    REEFING_INPUTS,
    RESULT_COLUMNS,
    STATUS_MEANINGS,
    check_known,
    complete_inputs,
)
from pipeline.model.results import (
    CONTINUED_COLUMN,
    CONTINUED_STATUS_NAMES,
    STATUS_NAMES,
    Labels,
    as_text,
    continued_status_names,
    reefed_result_columns,
    result_columns,
    result_label_columns,
    results_frame,
    status_reasons,
)
from pipeline.model.parameters import MODE_CODES, PARAMETER_SLOTS, parameter_matrix

if TYPE_CHECKING:  # pandas takes 0.2 s to import: only the functions returning a DataFrame do
    import pandas as pd

__all__ = [
    "CONTINUED_STATUS_MEANINGS",
    "CONTINUED_STATUS_NAMES",
    "MODE_CODES",
    "PARAMETER_SLOTS",
    "ROW_NUMERICS",
    "STATUS_MEANINGS",
    "STATUS_NAMES",
    "InflationResult",
    "FactoredBands",
    "Labels",
    "as_text",
    "batch_parameters",
    "block_count",
    "inflate",
    "inflate_batch",
    "inflate_batch_bands",
    "inflate_batch_history",
    "new_band_counts",
    "new_results",
    "numerics",
    "parameter_matrix",
    "result_columns",
    "result_label_columns",
    "run_kernel",
    "run_kernel_bands",
    "run_kernel_history",
]

#: Numerics that a column of a batch may set row by row.
ROW_NUMERICS = (*NUMERICS_INPUTS, "max_steps")


@dataclass(frozen=True)
class InflationResult:
    """Result of one case of the inflation model (dimensionless, [1]).

    Attributes
    ----------
    status : one of :data:`STATUS_NAMES`' values: how the opening ended.
    t_inflation : t_i*, the time at which r_c reaches 1 [-]; NaN unless inflated.
    fx_max : f_x0, the largest f_x from t* = 0 to full inflation (to the end of a case
        that did not inflate) [-].
    t_fx_max : t* of that maximum [-].
    fx_peak : the largest f_x of the whole history [-]; fx_max in the paper mode.
    t_fx_peak : t* of that maximum [-].
    fx_at_inflation : f_x at full inflation (the opening's equations) [-]; NaN unless
        inflated.
    x_f_at_inflation : x_f at full inflation, the inflation distance over R_p [-].
    velocity_ratio_at_inflation : dx_f/dt* at full inflation [-].
    continued_status : how the held phase of the continued mode ended, one of
        :data:`CONTINUED_STATUS_MEANINGS`; "not_continued" without one.
    t_end : t* at the end of the integration [-].
    x_f_end : forebody distance x_f / R_p travelled by then [-].
    velocity_ratio_end : dx_f/dt*, the forebody's velocity over V0 at the end [-].
    r_c_end : r_c at the end [-].
    gamma_end_rad : trajectory angle at the end [rad].
    fx_end : f_x at the end [-].
    n_steps, n_rejected, n_rhs : accepted steps, rejected steps, right-hand-side evaluations.
    status_reason : "" for an inflated case; otherwise the input and the bound behind its
        status (:func:`pipeline.model.results.status_reasons`: for ``invalid_input``
        which input is out of which bound, for ``collapsed`` C_R / C_D against the
        opening limit).
    history : DataFrame with columns t, x_f, dxf_dt, r_c, drc_dt, gamma_rad, f_x, phase
        (0 opening, 1 held at full inflation, 2 held at a reefed radius) and stage (0
        full, i reefed stage i) on the requested grid, or None.
    stages : the reefed stages' results by name
        (:data:`pipeline.model.inputs.REEFED_RESULT_COLUMNS`: statuses and peak_stage as
        text, the rest dimensionless numbers); statuses "none" for an unreefed case.
    """

    status: str
    t_inflation: float
    fx_max: float
    t_fx_max: float
    fx_peak: float
    t_fx_peak: float
    fx_at_inflation: float
    x_f_at_inflation: float
    velocity_ratio_at_inflation: float
    continued_status: str
    t_end: float
    x_f_end: float
    velocity_ratio_end: float
    r_c_end: float
    gamma_end_rad: float
    fx_end: float
    n_steps: int
    n_rejected: int
    n_rhs: int
    status_reason: str = ""
    history: pd.DataFrame | None = field(default=None, repr=False)
    stages: dict[str, float | str] = field(default_factory=dict, repr=False)

    @property
    def inflated(self) -> bool:
        return self.status == "inflated"


def _result(status_code: int, out: np.ndarray, history: pd.DataFrame | None, p: np.ndarray) -> InflationResult:
    values: dict[str, float | int | str] = dict(zip(RESULT_COLUMNS, out.tolist()))
    for name in COUNT_COLUMNS:
        values[name] = int(values[name])
    values["continued_status"] = str(continued_status_names(out[CONTINUED_COLUMN:CONTINUED_COLUMN + 1])[0])
    reason = str(status_reasons(p[None, :], np.array([status_code]), out[None, :])[0])
    stages = {name: column[0].item() if isinstance(column, np.ndarray) else column.text()[0]
              for name, column in reefed_result_columns(out[None, :]).items()}
    return InflationResult(status=STATUS_NAMES[int(status_code)], history=history,
                           status_reason=reason, stages=stages, **values)


def inflate(
    k_t: float,
    k_p: float,
    *,
    k_c: float | None = None,
    c_d: float = inputs.DGB_SUBSONIC_C_D,
    c_r: float | None = None,
    b_x: float = inputs.PAPER_B_X,
    b_r: float = inputs.PAPER_B_R,
    froude: float = inputs.PAPER_FROUDE,
    x0: float = inputs.PAPER_X0,
    r0: float = inputs.PAPER_R0,
    gamma0: float = INPUT_DEFAULTS["gamma0"],
    dxdt0: float = INPUT_DEFAULTS["dxdt0"],
    drdt0: float = INPUT_DEFAULTS["drdt0"],
    rtol: float = inputs.DEFAULT_RTOL,
    atol: float = inputs.DEFAULT_ATOL,
    t_max: float = inputs.DEFAULT_T_MAX,
    max_steps: int = inputs.DEFAULT_MAX_STEPS,
    collapse_fraction: float = inputs.DEFAULT_COLLAPSE_FRACTION,
    stall_velocity_ratio: float = inputs.DEFAULT_STALL_VELOCITY_RATIO,
    mode: str = inputs.DEFAULT_MODE,
    post_inflation: float = inputs.DEFAULT_POST_INFLATION,
    history: bool | int | np.ndarray = False,
    reef_radius_1: float = REEFING_INPUT_DEFAULTS["reef_radius_1"],
    reef_radius_2: float = REEFING_INPUT_DEFAULTS["reef_radius_2"],
    reef_radius_3: float = REEFING_INPUT_DEFAULTS["reef_radius_3"],
    disreef_t_star_1: float = REEFING_INPUT_DEFAULTS["disreef_t_star_1"],
    disreef_t_star_2: float = REEFING_INPUT_DEFAULTS["disreef_t_star_2"],
    disreef_t_star_3: float = REEFING_INPUT_DEFAULTS["disreef_t_star_3"],
    **unknown: float,
) -> InflationResult:
    """Integrate one inflation, Eqs. 7-10 of [1], from r_c = r0 to full inflation (and on,
    in the continued mode).

    The defaults are the paper's parameters [1] (:data:`INPUT_DEFAULTS`: c_r = 0.77 c_d,
    B_x = 0.5, B_r = 1, r0 = 0.25, Fr = 100, x0 = 1.5 / 0.35) and the numerics of
    :data:`NUMERICS_DEFAULTS`. They describe the paper's subsonic disk-gap-band; they are
    not a calibration of any other parachute (the Monte Carlo always passes every input).

    Parameters
    ----------
    k_t : total system mass ratio (m_f + m_p) / (4/3 rho pi R_p^3) [-]; ``inf`` for a
        system that does not decelerate (a wind tunnel). Must exceed ``k_c`` and be at
        least ``k_p``.
    k_p : parachute mass ratio m_p / (4/3 rho pi R_p^3) [-], >= 0.
    k_c : canopy mass ratio k_p m_c / m_p [-]; default k_p / 2 (the paper's canopy mass of
        half the parachute mass). 0 <= k_c <= k_p.
    c_d : drag coefficient based on S_p = pi R_p^2 [-]; default the subsonic
        disk-gap-band value :data:`DGB_SUBSONIC_C_D`.
    c_r : radial force coefficient [-]; default 0.77 c_d, the paper's C_R / C_D fitted to
        its low-altitude subsonic disk-gap-band tests under the subsonic C_D [1].
    b_x, b_r : axial and radial apparent-mass coefficients [-]; default the paper's 0.5
        and 1 (the imporous guesses B_x = 1, B_r = 2 halved for porosity) [1].
    froude : Fr = V0 / (g R_p)^(1/2) [-]; ``inf`` for no gravity; default 100 [1].
    x0 : (L_s + R_0) / R_p [-]; default 1.5 / 0.35 (L_s = D_0, R_p = 0.35 D_0). The
        cone-sphere exists up to full inflation only if x0 > 1 + pi/2.
    r0 : initial r_c, in (0, 1) [-]; default the paper's 0.25, "typical of the projected
        radius at bag strip" of its disk-gap-band tests [1].
    gamma0 : initial trajectory angle below the horizontal [rad], |gamma0| < pi/2.
    dxdt0, drdt0 : initial dx_f/dt* (= dx_c/dt*) and dr_c/dt* [-]; default 1 and 0 [1].
    rtol, atol : relative and absolute local error tolerances of the Dormand-Prince 5(4)
        integrator [-].
    t_max : end of the integration if the canopy has not opened [-] (t*).
    max_steps : most accepted steps.
    collapse_fraction : the canopy counts as collapsed when r_c <= collapse_fraction * r0.
    stall_velocity_ratio : the system counts as stalled when dx_f/dt* falls to this [-].
    mode : "continued" (the default, the Monte Carlo's; beyond [1]: after full inflation
        hold the canopy at r_c = 1 and integrate on) or "paper" (stop at full inflation,
        as [1]); see :data:`MODES`. t_i* and f_x0 are the same in both.
    post_inflation : length of the continued mode's held phase over t_i* [-], >= 0: it
        ends at t* = (1 + post_inflation) t_i* (or earlier at a stall, slack lines, t_max).
    history : False for none; True for 201 points from 0 to the end; an integer for that
        many points; or an array of t* values. Recorded from the dense output.
    reef_radius_1, reef_radius_2, reef_radius_3 : the reefed stages' radii r_r = R_r / R_p
        [-] (docs/reefing.md s. 1), ascending, above collapse_fraction r0 and at most 1;
        NaN (the default): no such stage (the stages given are 1..n). A stage at or
        below r0 is tight: held from t* = 0 (s. 2). A radius of 1 is the full opening.
    disreef_t_star_1, disreef_t_star_2, disreef_t_star_3 : their release times t* from
        t* = 0 [-] (inf, the default: never released); a stage whose release is not after
        its start (0 for the first, the previous release for the others) is skipped.
        Not NaN for a stage that is given. See :func:`pipeline.model.kernel.integrate_on_grids`.

    Returns
    -------
    InflationResult; status ``invalid_input`` (with its ``status_reason``) for an input
    out of its domain.

    Raises
    ------
    InputError
        An argument that is not an input of the model (e.g. ``C_R``), named, with the
        closest input's name.
    """
    import pandas as pd

    check_known(unknown, [*INPUT_DEFAULTS, *NUMERICS_DEFAULTS, *REEFING_INPUTS, "history"],
                "inflate: argument")
    arguments = dict(locals())  # every parameter above, by name
    reefing = inputs.check_numbers({name: arguments[name] for name in REEFING_INPUTS})
    p = parameter_matrix(complete_inputs(arguments) | numerics(arguments) | reefing, 1)[0]
    out = np.empty(_k.N_OUT)
    empty_grid = np.empty(0)
    if history is False or history is None:
        status = _k.integrate(p, empty_grid, out, np.empty((0, _k.N_HIST)), _k.new_work())
        return _result(status, out, None, p)
    if isinstance(history, (bool, int, np.integer)):
        n_points = 201 if history is True else int(history)
        status = _k.integrate(p, empty_grid, out, np.empty((0, _k.N_HIST)), _k.new_work())
        t_end = out[_k.O_T_END]
        if not math.isfinite(t_end) or t_end <= 0.0:
            return _result(status, out, pd.DataFrame(columns=HISTORY_COLUMNS, dtype=float), p)
        grid = np.linspace(0.0, t_end, n_points)
    else:
        grid = np.ascontiguousarray(history, dtype=float)
        if grid.ndim != 1 or np.any(np.diff(grid) < 0):
            raise ValueError("history: expected an ascending one-dimensional array of t*")
    hist = np.empty((grid.shape[0], _k.N_HIST))
    status = _k.integrate(p, grid, out, hist, _k.new_work())
    frame = pd.DataFrame(hist, columns=HISTORY_COLUMNS)
    frame = frame[np.isfinite(frame["t"].to_numpy())].reset_index(drop=True)
    return _result(status, out, frame, p)


def numerics(settings: Mapping[str, float | str]) -> dict[str, float | str]:
    """The settings of :data:`NUMERICS_DEFAULTS` from ``settings`` (which may hold other
    names too), defaults where absent."""
    return inputs.check_numbers({name: settings.get(name, default) for name, default in NUMERICS_DEFAULTS.items()})


def batch_parameters(cases: pd.DataFrame | Mapping[str, np.ndarray], mode: str = inputs.DEFAULT_MODE,
                     **settings: float | str) -> np.ndarray:
    """The kernel's parameter matrix (n, N_PARAMS) for the rows of ``cases``.

    ``cases`` is a DataFrame or a mapping of column names to arrays of one value per
    case. Columns named as :data:`INPUT_DEFAULTS` are read; missing optional ones take
    their defaults. ``settings`` are those of :data:`NUMERICS_DEFAULTS` (defaults where
    absent); columns ``rtol``, ``atol``, ``t_max``, ``max_steps`` override them row by
    row when present; ``mode`` as in :func:`inflate` (default the Monte Carlo's
    "continued"). Columns of the reefed stages (:data:`REEFING_INPUTS`, as the arguments
    of :func:`inflate`) are optional: absent, no stage. Raises KeyError for a missing
    required column, InputError for a column or a setting that is not an input (a
    misspelled ``C_R`` would otherwise run with the default c_r).
    """
    check_known(settings, NUMERICS_DEFAULTS, "inflate_batch: setting")
    check_known(cases.keys(), [*INPUT_DEFAULTS, *ROW_NUMERICS, *REEFING_INPUTS], "inflate_batch: column")
    columns = {name: inputs.number_column(name, cases[name])
               for name in (*INPUT_DEFAULTS, *ROW_NUMERICS, *REEFING_INPUTS) if name in cases}
    try:
        completed = complete_inputs(columns)
    except KeyError as exc:
        raise KeyError(f"inflate_batch: {exc.args[0]} (a column of cases)") from None
    values = completed | numerics({**settings, "mode": mode}) | {
        k: v for k, v in columns.items() if k in ROW_NUMERICS or k in REEFING_INPUTS}
    return parameter_matrix(values, len(columns["k_t"]))


def inflate_batch(cases: pd.DataFrame, mode: str = inputs.DEFAULT_MODE, **settings: float | str) -> pd.DataFrame:
    """Integrate every row of ``cases``, in parallel over rows (numba ``prange``).

    Parameters
    ----------
    cases : one row per case, columns named as the arguments of :func:`inflate`
        (``k_t`` and ``k_p`` required; missing optional columns take the defaults of
        :data:`INPUT_DEFAULTS`, e.g. ``k_c`` = k_p / 2, ``c_r`` = 0.77 c_d, ``gamma0`` = 0).
    mode : "continued" (the default, the Monte Carlo's) or "paper", as in :func:`inflate`.
    settings : rtol, atol, t_max, max_steps, collapse_fraction, stall_velocity_ratio,
        post_inflation, as in :func:`inflate` (defaults :data:`NUMERICS_DEFAULTS`);
        columns ``rtol``, ``atol``, ``t_max``, ``max_steps`` override them row by row.

    Returns
    -------
    DataFrame with the index and order of ``cases``: ``status``, the columns of
    :data:`RESULT_COLUMNS`, those of :data:`pipeline.model.inputs.REEFED_RESULT_COLUMNS`
    when a case has a reefed stage (columns ``reef_radius_i``, ``disreef_t_star_i``), and
    ``status_reason`` (:func:`results_frame`). The
    thread count is numba's (``numba.set_num_threads``);
    the numbers do not depend on it.
    """
    params = batch_parameters(cases, mode=mode, **settings)
    out, status = run_kernel(params)
    return results_frame(out, status, params, cases.index)


def run_kernel(params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Run the batch kernel on a parameter matrix; returns (results, status codes)."""
    params = np.ascontiguousarray(params, dtype=float)
    n = params.shape[0]
    out, status = new_results(n)
    if n:
        _k.integrate_batch(params, out, status, block_count(n))
    return out, status


def new_results(n_cases: int) -> tuple[np.ndarray, np.ndarray]:
    """Arrays for the kernel's results of ``n_cases`` cases: (n, N_OUT) float64 and the
    status codes (n,) int64, uninitialised."""
    return np.empty((n_cases, _k.N_OUT)), np.empty(n_cases, dtype=np.int64)


def inflate_batch_bands(cases: pd.DataFrame, grid_t_star: np.ndarray, grid_time: np.ndarray,
                        time_to_t_star: np.ndarray, grid_t_normalized: np.ndarray,
                        force_scale: np.ndarray, fx_edges: np.ndarray, force_edges: np.ndarray,
                        counts: Sequence[np.ndarray], factored: FactoredBands | None = None,
                        stage_axes: int = 0, mode: str = inputs.DEFAULT_MODE,
                        **settings: float | str) -> pd.DataFrame:
    """:func:`inflate_batch`, and the histograms of every case's force on band grids,
    from one integration per case (dense output at the grid points).

    Parameters
    ----------
    cases, mode, settings : as for :func:`inflate_batch`.
    grid_t_star : ascending grid of t* [-].
    grid_time : ascending grid of time in any unit (e.g. [s]); case i's t* is
        grid_time * time_to_t_star[i].
    time_to_t_star : per case, t* per unit of grid_time (e.g. V0 / R_p [1/s]).
    grid_t_normalized : ascending grid of t / t_i* [-] (a case that does not inflate
        has no value there).
    force_scale : per case, the force of f_x = 1 (e.g. q0 S_p [N]).
    fx_edges, force_edges : ascending bin edges of f_x [-] and of the force.
    counts : int64 arrays from :func:`new_band_counts`, added to in place: f_x on
        grid_t_star, the force on grid_time, f_x and the force on grid_t_normalized,
        and with ``factored`` two more: ln of the factored force on grid_time and on
        grid_t_normalized. Per grid point [underflow, bins, overflow, NaN] (NaN: the
        case had ended), the layout of :meth:`pipeline.stats.QuantileBands.from_counts`.
    factored : the force with each case's model-form factors, counted as well
        (:class:`FactoredBands`); None: only the model's.
    stage_axes : the per-stage t / t_i axes after the whole case's, for reefed cases: 0,
        or their reefed stages + 1; each stage's force at (t* - its start) / its own
        inflation time, up to its release (:func:`pipeline.model.band_pass.run_kernel_bands`).

    Returns
    -------
    The results DataFrame of :func:`inflate_batch`, bit-identical to it.
    """
    params = batch_parameters(cases, mode=mode, **settings)
    out, status = run_kernel_bands(params, grid_t_star, grid_time, time_to_t_star, grid_t_normalized,
                                   force_scale, fx_edges, force_edges, counts, factored=factored,
                                   stage_axes=stage_axes)
    return results_frame(out, status, params, cases.index)


def block_count(n_cases: int) -> int:
    """Blocks of cases for the parallel kernels: enough for load balance on any thread
    count (blocks differ in cost), few enough that scratch allocation is negligible.
    The results do not depend on it."""
    return max(1, min(n_cases, 256))


def inflate_batch_history(
    cases: pd.DataFrame,
    grid: np.ndarray,
    normalized: bool = False,
    mode: str = inputs.DEFAULT_MODE,
    **settings: float | str,
) -> tuple[pd.DataFrame, np.ndarray]:
    """Results and time histories of every row of ``cases`` on a grid.

    Parameters
    ----------
    cases : as for :func:`inflate_batch`.
    grid : ascending grid of t*, common to all cases (shape (m,)) or one row per case
        (shape (n, m)); or, when ``normalized``, a common grid of t* / t_i* (in [0, 1],
        or to 1 + post_inflation in the continued mode; each case is then integrated
        twice: once to find its t_i*, once to record).
        Grid points below zero are skipped.
    mode, settings : as for :func:`inflate_batch`.

    Returns
    -------
    (results DataFrame, history array of shape (n, m, 9) with the columns of
    :data:`HISTORY_COLUMNS`; NaN where a case had ended or, when normalized, where a case
    did not inflate).
    """
    params = batch_parameters(cases, mode=mode, **settings)
    out, status, hist = run_kernel_history(params, grid, normalized)
    return results_frame(out, status, params, cases.index), hist


def run_kernel_history(params: np.ndarray, grid: np.ndarray,
                       normalized: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Results and time histories of every row of a parameter matrix
    (:func:`batch_parameters`) on a grid (as for :func:`inflate_batch_history`); returns
    (results, status codes, history array of shape (n, m, 9))."""
    grid = np.asarray(grid, dtype=float)
    n = params.shape[0]
    if normalized:
        out, _ = run_kernel(params)
        t_i = out[:, _k.O_T_INFLATION]
        grid = np.where(np.isfinite(t_i)[:, None], t_i[:, None] * grid[None, :], -1.0)
    grids = np.ascontiguousarray(np.broadcast_to(grid, (n, grid.shape[-1])))
    out = np.empty((n, _k.N_OUT))
    status = np.empty(n, dtype=np.int64)
    hist = np.empty((n, grids.shape[1], _k.N_HIST))
    if n:
        _k.integrate_batch_history(params, grids, out, status, hist, block_count(n))
    return out, status, hist
