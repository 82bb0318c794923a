"""Compiled kernel: Eqs. 7-10 of [1] and an adaptive Dormand-Prince 5(4) integrator.

Everything numba compiles lives in this one module. numba's on-disk cache keys a
function on its own source file only (numba issue #1833), so a jitted callee imported
from another module could change without the caller being recompiled (a stale, silently
wrong answer). In one file, any edit invalidates the cache of every function that uses
it (tests/unit/test_kernel_cache.py holds the module to that).

Map of the module, in its order:

- Layouts: a case's parameters (P_*), modes, the state (Y_*), results (O_*), history
  columns (H_*), the scratch rows (W_*), the band layouts (G_*, CS_*, E_*, B_*), kept
  steps (STEP_*, KS_*), statuses (ST_*).
- Phases: the phase codes (PHASE_*), the run record of a case (RUN_DTYPE) and the named
  tuples that group the jitted functions' arguments (Model, Coefficients, Dense, CaseIO,
  CaseBands, Batch, BandCounts, LaneCases).
- The Dormand-Prince tableau [2] (DP_A, DP_B, DP_E, DENSE_P [4] and their entries as
  constants), the bands' quartic, the controller's constants, the polynomials of sin/cos.
- Equations: opening_terms, rhs (the opening), rhs_held (the held canopy), model_rhs
  (by phase), _validate.
- The Dormand-Prince step and dense output: step-size factor, initial step, dense
  output, a step's readiness and rejection.
- Events and peak location: terminal events, slack lines, the peak search, histories.
- Lanes: LANES cases stepped side by side (lane_step, lane_advance) and their hand-over
  to and from the scalar side.
- Bands: the force on the band grids from the kept steps (the whole case's, and a reefed
  case's per stage over each stage's own t / t_i: _replay_stage_bands), and the histograms.
- Phase switches: _start_held_phase, the reefed stages (_enter_stage, _start_reefed_hold,
  _release_stage, _case_ready), _end_phase.
- Drivers: _case_start, _step_finish, _case_end; integrate, integrate_on_grids (one
  case); integrate_cases (a block, in lanes); integrate_batch* (parallel batches).

State (dimensionless, t* = t V0 / R_p):  y = (x_f, dx_f/dt*, r_c, dr_c/dt*, gamma).
x_c is not a state: Eq. 6 is a holonomic constraint, x_f - x_c = f2(r_c).

A batch is integrated LANES cases at a time, side by side (see "Lanes" below): the
stages, error norm and dense output of a step, and the bookkeeping of an ordinary step,
in loops over the lanes that compile to vector instructions; all that branches per case
in scalar code with the same arithmetic, so that a case has the same bits in any lane,
beside any cases, as on its own (:func:`integrate_on_grids`).

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] Dormand, J. R. and Prince, P. J., "A family of embedded Runge-Kutta formulae",
       J. Comput. Appl. Math. 6, 1980, pp. 19-26.
.. [3] Hairer, E., Norsett, S. P. and Wanner, G., "Solving Ordinary Differential
       Equations I", 2nd ed., Springer, 1993, Sec. II.4 (step-size control, initial step)
       and II.6 (dense output).
.. [4] Shampine, L. F., "Some practical Runge-Kutta formulas", Math. Comp. 46, 1986
       (the dense-output coefficients used by scipy's RK45).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

# ---------------------------------------------------------------------------------------
# Layouts shared with the Python side (pipeline.model.api)
# ---------------------------------------------------------------------------------------
# Parameters of one case, in this order.
P_K_T, P_K_P, P_K_C, P_C_D, P_C_R, P_B_X, P_B_R, P_FROUDE, P_X0, P_R0, P_GAMMA0 = range(11)
P_DXDT0, P_DRDT0, P_RTOL, P_ATOL, P_T_MAX, P_MAX_STEPS, P_R_COLLAPSE, P_U_STALL = range(11, 19)
# The mode (MODE_PAPER or MODE_CONTINUED) and, in the continued mode, how long the canopy is
# held at full inflation, as a multiple of t_i*.
P_MODE, P_POST_INFLATION = 19, 20
# The reefed stages (docs/reefing.md), up to REEFED_STAGES of them: stage i's reefed radius
# r_r = R_r / R_p (NaN: no such stage; the stages given are 1..n, radii ascending in
# (r_collapse, 1]) and its release (disreef) time t* from t* = 0 (inf: never; a stage whose
# release is not after its start, 0 or the previous release, is skipped).
REEFED_STAGES = 3
P_REEF_RADIUS = 21  # stage i (1..REEFED_STAGES) at P_REEF_RADIUS + i - 1
P_DISREEF = P_REEF_RADIUS + REEFED_STAGES  # stage i at P_DISREEF + i - 1
# The parameters before the reefed stages: none of them may be NaN.
N_BASE_PARAMS = P_REEF_RADIUS
N_PARAMS = P_DISREEF + REEFED_STAGES

# Modes: stop at full inflation (the paper's), or hold the canopy at r_c = 1 and go on.
MODE_PAPER = 0
MODE_CONTINUED = 1

# State vector.
Y_XF, Y_UF, Y_R, Y_W, Y_GAMMA = range(5)
N_STATE = 5
# The rows of integrate()'s scratch array hold one more element than the state: the phase
# (PHASE_OPENING, PHASE_HELD or PHASE_REEFED), which model_rhs() reads to choose the
# equations. Carried
# in the state rows, it reaches every step helper without an argument of its own.
Y_PHASE = N_STATE
N_ROW = N_STATE + 1

# Results of one case, in this order.
(
    O_T_INFLATION,
    O_FX_MAX,
    O_T_FX_MAX,
    O_FX_PEAK,
    O_T_FX_PEAK,
    O_FX_AT_INFLATION,
    O_X_AT_INFLATION,
    O_VELOCITY_AT_INFLATION,
    O_CONTINUED_END,
    O_T_END,
    O_X_END,
    O_VELOCITY_END,
    O_R_END,
    O_GAMMA_END,
    O_FX_END,
    O_N_STEPS,
    O_N_REJECTED,
    O_N_RHS,
) = range(18)
# Per reefed stage i (1..REEFED_STAGES), at O_REEFED + (i - 1) N_REEFED_OUT + R_*: its status
# (REEF_* code), start, the t* at which r_c reached r_r, release, peak f_x from its start to
# its release (or the case's end) and its time, dx_f/dt* at the release, the reefing line's
# radial force f_r at its highest while held and its time. Then the full stage's start and
# peak (from its start to the end, held phase included) and the stage of the whole
# history's peak (0 full, i reefed i; NaN: none).
(R_STATUS, R_T_START, R_T_REACHED, R_T_DISREEF, R_FX_PEAK, R_T_FX_PEAK, R_VELOCITY_AT_DISREEF,
 R_LINE_PEAK, R_T_LINE_PEAK) = range(9)
N_REEFED_OUT = 9
O_REEFED = 18
O_FULL_T_START = O_REEFED + REEFED_STAGES * N_REEFED_OUT
O_FULL_FX_PEAK, O_FULL_T_FX_PEAK, O_PEAK_STAGE = range(O_FULL_T_START + 1, O_FULL_T_START + 4)
N_OUT = O_FULL_T_START + 4
# Codes of a reefed stage's status (names in pipeline.model.inputs.REEFED_STAGE_STATUS_LABELS,
# in this order).
REEF_NONE, REEF_REACHED, REEF_RELEASED_BEFORE_REACHED, REEF_SKIPPED, REEF_NOT_REACHED = range(5)

# History columns: t*, the state (N_STATE columns from H_STATE, in the order Y_*), f_x,
# the phase, the stage (0 full, i reefed stage i).
H_T, H_STATE, H_FX, H_PHASE, H_STAGE = 0, 1, 1 + N_STATE, 2 + N_STATE, 3 + N_STATE
N_HIST = 4 + N_STATE
# Rows of a case's scratch array (float64[N_WORK, N_ROW], :func:`new_work`): the first
# and last stages of the step (FSAL: the last becomes the next step's first), its dense
# output (4 rows, :func:`_dense_eval`) and the previous step's (the peak search brackets
# across two steps), the state at the start of the step, the fifth-order solution at its
# end and the previous step's start, two rows of scratch for a state and its
# derivatives, the force samples of the latest accepted step for the bands (f_x at
# theta = 0, 1/4, 1/2, 3/4, 1 of the step; NaN in the first: the step was cut at an
# event or the lines went slack in it, and its band values are the model's on the dense
# output point by point), and the band cursor.
(W_K_FIRST, W_K_LAST, W_Q, W_Q_PREV, W_Y, W_Y_NEW, W_Y_PREV, W_Y_TMP, W_D_TMP, W_FORCES,
 BAND_CURSOR) = (0, 1, 2, 6, 10, 11, 12, 13, 14, 15, 16)
N_WORK = 17
N_FORCE_SAMPLES = 5
# The band cursor (row BAND_CURSOR of the scratch array): the count of the case's steps
# kept for its band values (in column C_KEPT), which are evaluated once the case has
# ended and t_i* is known.
C_KEPT = 0
# The count of kept steps once the case has had more steps than their buffer holds.
STEPS_OVERFLOW = -1.0
# The band grids (a tuple, one values buffer each, in this order): t*; a time unit (e.g.
# [s]) for the model's force; the same unit for the force with each case's model-form
# factors, whose time the case's time factor stretches (empty: no factored bands); t / t_i*.
# The t / t_i* values (and their histograms' rows) come in segments of the grid's length:
# the whole case's over its t_i*, then, for a reefed case, each stage's own (reefed stage
# 1, 2, ..., the full stage last: :func:`_replay_stage_bands`); one segment unreefed.
G_T_STAR, G_TIME, G_TIME_FACTORED, G_T_NORMALIZED = range(4)
# Per-case scales of the bands (columns of float64[n, N_CASE_SCALES]): t* per unit of the
# time grid, for the model's force and for the factored force (over the case's time
# factor); the force of f_x = 1 (e.g. q0 S_p [N]), and that times the case's force factor.
CS_TIME_TO_T_STAR, CS_TIME_TO_T_STAR_FACTORED, CS_FORCE, CS_FORCE_FACTORED = range(4)
N_CASE_SCALES = 4
# Bin edges of the bands (a tuple): of f_x, of the force, of ln(factored force) (fewer than
# two: no factored bands).
E_FX, E_FORCE, E_LOG_FORCE_FACTORED = range(3)
# The band histograms (a tuple, in this order): f_x on t*, the force on time, f_x and the
# force on t / t_i*, and ln(factored force) on time and on t / t_i* (no grid points: none).
(B_T_STAR_FX, B_TIME_FORCE, B_T_NORMALIZED_FX, B_T_NORMALIZED_FORCE, B_TIME_FORCE_FACTORED,
 B_T_NORMALIZED_FORCE_FACTORED) = range(6)
N_BANDS = 6
# Rows of the kept-steps buffer of a lane of integrate_batch_bands (doubled for a case
# that needs more: about 45 steps is a typical case, both phases).
STEPS_CAPACITY = 1024
# A block's cases are counted into uint16 histograms of its own (integrate_batch_bands), added
# to the caller's int64 ones after at most NEAR_COUNT_CASES cases: a case adds one count to a
# row, so no slot can overflow.
NEAR_COUNT_DTYPE = np.uint16
NEAR_COUNT_CASES = 65535
# An ended case's slots wait in a row of BandCounts.pending; every PENDING_CASES cases they
# are counted a histogram row at a time (:func:`_count_pending`), so that the counting
# walks one row of a histogram at a time, not one slot in each of ~600 rows per case.
PENDING_CASES = 512
# Rows of a kept step (integrate_on_grids' buffer of the case's steps, N_STATE columns):
# its starting state and its 4 dense-output rows (kept only for a step whose force
# samples are not all finite), (t, h, t_end, phase, 1 / h) (columns KS_*), and the
# quartic (f0, a1, a2, a3, a4) through its force samples (W_FORCES, QUARTIC); where they
# are not all finite, 1 / h is NaN and the band values come from the model point by point
# on the dense output.
STEP_Y, STEP_Q, STEP_TIMES, STEP_QUARTIC = 0, 1, 5, 6
STEP_ROWS = 7
# Columns of row STEP_TIMES of a kept step.
KS_T, KS_H, KS_T_END, KS_PHASE, KS_INV_H = range(5)

# Status codes (names in pipeline.model.api.STATUS_NAMES).
ST_INFLATED = 0
ST_COLLAPSED = 1
ST_STALLED = 2
ST_NOT_INFLATED_BY_T_MAX = 3
ST_INVALID_INPUT = 4
ST_GEOMETRY_IMPOSSIBLE = 5
ST_STEP_SIZE_UNDERFLOW = 6
ST_STEP_LIMIT = 7
ST_NON_FINITE = 8
ST_SLACK_LINES = 9
# The opening reached full inflation, and the continued mode's held phase then failed
# numerically (step limit, step-size underflow, non-finite state): the case has no
# trustworthy peak, so it does not count as inflated.
ST_HELD_PHASE_FAILED = 10
# Ends only the continued phase: t* reached (1 + post_inflation) t_i*.
ST_END_REACHED = 11
# Ends only a reefed stage: t* reached its release; the case goes on (_release_stage).
ST_DISREEF = 12
ST_RUNNING = -1

# ---------------------------------------------------------------------------------------
# Phases
# ---------------------------------------------------------------------------------------
# A case runs through phases, each on its own equations and with its own end; a phase
# switch restarts the integrator (new first stage, initial step and peak search), so
# that no step, dense output or peak bracket spans it. The phase is carried in the run
# record (field ``phase``), in column Y_PHASE of the scratch state rows (which
# model_rhs() reads, so that it reaches every step helper without an argument), in lane
# row LN_HELD and in the histories (H_PHASE) and kept steps. What decides a phase, and
# what a new phase adds, is in one place each:
#   equations        model_rhs (scalar), _lane_model (lanes), _band_forces (bands);
#   its limits       the run record's r_target (the radius whose crossing ends an
#                    opening phase) and t_stop / stop_status (the time that ends it);
#   its events       _terminal_event (scalar), lane_advance (lanes, the same tests);
#   what comes next  _end_phase (at an event), _case_ready (at t_stop: a reefed stage's
#                    release, _release_stage), _start_held_phase and _start_reefed_hold.
# The opening (Eqs. 7-10 of [1]), then, in the continued mode, the canopy held at full
# inflation. A reefed opening (docs/reefing.md) runs through its stages first: each an
# opening towards the stage's reefed radius r_r (r_target) until its release (t_stop),
# the canopy held at r_r once it gets there (PHASE_REEFED: the held canopy's equations at
# r_c = r_r), released at the stage's disreef time towards the next stage's radius, or
# towards r_c = 1 after the last (the full stage, code 0). The run record's ``stage``
# says which; a reefed branch lives only in the phase switches, never in a step.
PHASE_OPENING = 0
PHASE_HELD = 1
PHASE_REEFED = 2

# A case's run between steps, one record per lane (integration loop's variables). The
# status fields: ``status`` the current phase's (ST_RUNNING while it runs),
# ``stop_status`` the one that reaching t_stop sets, ``last_failure`` the one a step
# size underflow would report (the latest rejected step's cause), ``opening_status`` the
# opening's once a later phase has started.
RUN_DTYPE = np.dtype([
    ("t", np.float64), ("h", np.float64),  # time and the next step size
    # The peak search's samples of f_x, every half step: (t1, f1) the latest, (t0, f0) the
    # one before; (best_t, best_f) the phase's highest.
    ("t0", np.float64), ("f0", np.float64), ("t1", np.float64), ("f1", np.float64),
    ("best_t", np.float64), ("best_f", np.float64),
    ("t_prev", np.float64), ("h_prev", np.float64),  # the previous step
    # The highest f_x of the phases before the current one (the opening's peak once the
    # canopy is held at full inflation), and the stage in which it was.
    ("open_t", np.float64), ("open_f", np.float64), ("open_stage", np.int64),
    ("stage", np.int64),  # the current stage: 0 full, i reefed stage i
    ("t_stop", np.float64), ("r_target", np.float64),  # the phase's limits
    ("status", np.int64), ("stop_status", np.int64), ("last_failure", np.int64),
    ("opening_status", np.int64),
    ("n_steps", np.float64), ("n_rejected", np.float64), ("n_rhs", np.float64),  # counts
    ("i_grid", np.int64),  # the next history grid point
    ("phase", np.int64),  # PHASE_*
    ("mu_t", np.float64), ("inv_fr2", np.float64),  # 1 / k_t and 1 / Fr^2 (0 for inf)
])

# Argument groups of the jitted functions (numba compiles these named tuples as structs:
# no allocation, no reference count of their own).
#: A case's model: its parameters (P_*) and the two constants derived from them.
Model = namedtuple("Model", ("p", "mu_t", "inv_fr2"))
#: The coefficients of the opening's equations (:func:`opening_terms`).
Coefficients = namedtuple("Coefficients", ("kc", "cd", "cr", "bx", "br", "x0", "mu_t",
                                           "inv_fr2"))
#: A step [t, t + h] on its dense output: its starting state y and rows q (_dense_eval).
Dense = namedtuple("Dense", ("t", "h", "y", "q"))
#: One case's inputs and outputs: its parameters, history grid and rows, results.
CaseIO = namedtuple("CaseIO", ("p", "grid", "hist", "out"))
#: One case's bands (:func:`integrate_on_grids`): the band grids (G_*), the case's
#: scales (CS_*), its values buffers (G_*) and the buffer of its kept steps.
CaseBands = namedtuple("CaseBands", ("grids", "scales", "values", "steps"))
#: A batch's cases (:func:`integrate_cases`): their parameters, history grids and rows
#: (one row per case, or one with no points), results and statuses.
Batch = namedtuple("Batch", ("params", "grids", "hists", "out", "status"))
#: A batch's band counting: whether it counts (``on``), the band grids (G_*), the
#: cases' scales (CS_*), the bin edges (E_*), the histograms (B_*, NEAR_COUNT_DTYPE), and
#: the slots of the cases ended but not yet counted (``pending``: a row per case, the
#: histograms' rows one after another, B_* order; ``n_pending``: int64[1], how many).
BandCounts = namedtuple("BandCounts", ("on", "grids", "case_scales", "edges", "counts",
                                       "pending", "n_pending"))
#: The per-lane memory of a batch: the case in each lane (-1: none), the lanes' scratch
#: arrays, run records, kept-steps buffers and band values buffers (G_*).
LaneCases = namedtuple("LaneCases", ("case_of", "works", "runs", "steps", "values"))

# ---------------------------------------------------------------------------------------
# Dormand-Prince 5(4) Butcher tableau [2]
# ---------------------------------------------------------------------------------------
# The nodes (unused by the stages: the right-hand side does not depend on t*).
DP_C = np.array([0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0])
DP_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0,
         0.0, 0.0],
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0],
    ]
)
# Fifth-order weights: the solution that the step propagates.
DP_B = np.array([35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0,
                 0.0])
# Error weights: fifth- minus fourth-order weights.
DP_E = np.array([71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0,
                 22.0 / 525.0, -1.0 / 40.0])
# The same as plain floats, which numba compiles as constants. Row 7 of A gives the point of
# stage 7, which is the fifth-order solution (first same as last, FSAL: row 7 of A equals
# the weights), so its derivative is the next step's first stage.
A21 = float(DP_A[1, 0])
A31, A32 = map(float, DP_A[2, :2])
A41, A42, A43 = map(float, DP_A[3, :3])
A51, A52, A53, A54 = map(float, DP_A[4, :4])
A61, A62, A63, A64, A65 = map(float, DP_A[5, :5])
A71, A73, A74, A75, A76 = (float(DP_A[6, j]) for j in (0, 2, 3, 4, 5))
E1, E3, E4, E5, E6, E7 = (float(DP_E[j]) for j in (0, 2, 3, 4, 5, 6))
# Dense output of order 4 [4]: y(t + th h) = y + h sum_i k_i sum_j P[i, j] th^(j+1).
DENSE_P = np.array(
    [
        [1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0,
         -12715105075.0 / 11282082432.0],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0,
         87487479700.0 / 32700410799.0],
        [0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0,
         -10690763975.0 / 1880347072.0],
        [0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0,
         701980252875.0 / 199316789632.0],
        [0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0,
         -1453857185.0 / 822651844.0],
        [0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0,
         69997945.0 / 29380423.0],
    ]
)

# The same as plain floats (row 2 is zero; row 1 is 1, 0, 0, 0).
(P12, P13, P14), (P32, P33, P34), (P42, P43, P44), (P52, P53, P54), (P62, P63, P64), (
    P72, P73, P74) = (tuple(map(float, DENSE_P[s, 1:])) for s in (0, 2, 3, 4, 5, 6))

# The band values of a step from its force samples at theta = 0, 1/4, 1/2, 3/4, 1: the
# quartic through them, f(theta) = f0 + theta (a1 + theta (a2 + theta (a3 + theta a4))),
# a_j = sum_k QUARTIC[j, k] f_k (the inverse of the nodes' Vandermonde matrix): within
# 2e-8 of the peak force of the model on the dense output point by point (a test allows
# 1e-6; a band bin is 1e-3 of the peak), at a fifth of the cost of the model there.
QUARTIC = np.array([
    [1.0, 0.0, 0.0, 0.0, 0.0],
    [-25.0 / 3.0, 16.0, -12.0, 16.0 / 3.0, -1.0],
    [70.0 / 3.0, -208.0 / 3.0, 76.0, -112.0 / 3.0, 22.0 / 3.0],
    [-80.0 / 3.0, 96.0, -128.0, 224.0 / 3.0, -16.0],
    [32.0 / 3.0, -128.0 / 3.0, 64.0, -128.0 / 3.0, 32.0 / 3.0],
])
(Q10, Q11, Q12, Q13, Q14), (Q20, Q21, Q22, Q23, Q24), (Q30, Q31, Q32, Q33, Q34), (
    Q40, Q41, Q42, Q43, Q44) = (tuple(map(float, QUARTIC[j])) for j in range(1, 5))

# Step-size controller [3]: safety factor, bounds on the change per step.
SAFETY, FACTOR_MIN, FACTOR_MAX = 0.9, 0.2, 10.0
# SAFETY err^(-1/5) without a libm call (which keeps a loop over lanes from vectorising):
# err clamped to [2^-18, 2^11] (beyond, the factor is clipped to FACTOR_MAX or FACTOR_MIN
# anyway), scaled by powers of two into [1, 2), then x^(-1/5) there from its Chebyshev
# interpolant of degree 12 in s = 2 x - 3 (relative error 8e-12), as monomial
# coefficients.
FACTOR_ERR_MIN, FACTOR_ERR_MAX = 2.0**-18, 2.0**11
FIFTH_ROOT_POLY = (
    0.9221079114817283, -0.061473860694000494, 0.012294772130530844, -0.003005390741963702,
    0.0008014376282980536, -0.00022438655410371842, 6.482236599244627e-05,
    -1.9192800427732428e-05, 5.758645905078881e-06, -1.657676431426389e-06,
    5.076358384553815e-07, -2.298789054620049e-07, 7.175784293809371e-08,
)
(FR0, FR1, FR2, FR3, FR4, FR5, FR6, FR7, FR8, FR9, FR10, FR11, FR12) = FIFTH_ROOT_POLY
# Peak search inside a step: golden-section iterations (0.618^60 of a step: below
# round-off in t*), and event location: bracketing iterations on the dense output.
GOLDEN = 0.6180339887498949
PEAK_ITERATIONS = 60
EVENT_ITERATIONS = 60

# IEEE arithmetic (a division by zero gives inf or NaN, which the integrator turns into a
# status) rather than Python's ZeroDivisionError; cached on disk (see the module's note).
JIT_OPTIONS = {"cache": True, "error_model": "numpy"}
# The parts of a step that integrate() calls at every step work in views of its scratch
# arrays and allocate nothing: compiled without numba's reference counting (NRT), whose
# atomic increments and decrements of every array argument at every call cost 15-25 % of
# the run time per part; with it off the split costs nothing measurable. Allocating
# inside them does not compile.
STEP_JIT_OPTIONS = {**JIT_OPTIONS, "_nrt": False}

HALF_PI = 0.5 * math.pi
PI_SQUARED_MINUS_4 = math.pi * math.pi - 4.0

# Minimax polynomials of sin and cos on [-pi/4, pi/4] (fdlibm's __kernel_sin and
# __kernel_cos, Sun Microsystems 1993: relative error below 2^-58 before rounding), for
# the trajectory angle: a libm call spills every live floating-point register (two cost
# about a third of a right-hand side) and keeps a loop over lanes from vectorising.
SIN_COS_POLY_LIMIT = 0.25 * math.pi
SIN_COS_FOLD_LIMIT = 0.75 * math.pi
S1, S2, S3, S4, S5, S6 = (
    -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
    2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10,
)
C1, C2, C3, C4, C5, C6 = (
    4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
    -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11,
)


# ---------------------------------------------------------------------------------------
# Equations: Eqs. 7-10 of [1] in the opening, the held canopy, the inputs' checks
# ---------------------------------------------------------------------------------------
@njit(inline="always", **JIT_OPTIONS)
def _sin_cos(x):
    """(sin x, cos x) from the polynomials S*, C* on [-pi/4, pi/4] (within an ulp or so of
    libm's there), and on pi/4 < |x| <= 3 pi/4 from the same polynomials at pi/2 - |x|
    (sin x = +-cos(pi/2 - |x|), cos x = sin(pi/2 - |x|); the subtraction is exact, the
    argument off by the rounding of pi/2, 6e-17). NaN beyond 3 pi/4: a trajectory angle
    stays inside +-pi/2 (Eq. 10: dgamma/dt* vanishes with cos gamma), so only a stage of
    a step that blew up gets there, and the error control rejects it.

    Branch-free (selects, no calls), so that a loop over lanes compiles to vector
    instructions."""
    ax = abs(x)
    folded = ax > SIN_COS_POLY_LIMIT
    xr = (HALF_PI - ax) if folded else x
    z = xr * xr
    s = xr + z * xr * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    c = 1.0 - (0.5 * z - z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))))
    sin_x = math.copysign(c, x) if folded else s
    cos_x = s if folded else c
    if ax > SIN_COS_FOLD_LIMIT:
        sin_x = np.nan
        cos_x = np.nan
    return sin_x, cos_x


@njit(inline="always", **JIT_OPTIONS)
def opening_terms(uf, r, w, gam, coefficients):
    """The 2x2 solve of :func:`rhs` at the state (dx_f/dt*, r_c, dr_c/dt*, gamma) of a
    case with ``coefficients`` (:class:`Coefficients`: k_c, C_D, C_R, B_x, B_r, x0 of its
    parameters, 1 / k_t, 1 / Fr^2): ((3/8) f_x, d2r_c/dt*2, mu, sin(gamma)/Fr^2, cos(gamma), ok), ok False
    (and the numbers meaningless) where the cone-sphere does not exist.

    Inlined (inline="always") into :func:`rhs`, the lane stages and :func:`_band_forces`,
    which give the same bits; straight-line code (no early exit, no call) so that a loop
    over lanes or band grid points compiles to vector instructions.
    """
    kc, cd, cr, bx, br, x0, mu_t, inv_fr2 = coefficients
    a = x0 - HALF_PI * r  # ray from the confluence point to the maximum diameter
    f2_sq = a * a - r * r
    ok = (r > 0.0) & (f2_sq > 0.0)
    # One division and one square root give every power of f2 that the equations use.
    inv_f2_sq = 1.0 / f2_sq
    inv_f2 = math.sqrt(inv_f2_sq)
    f1 = math.pi * a + 2.0 * r
    sin_theta = r / a
    tan_theta = r * inv_f2
    c1 = 0.5 * f1 * inv_f2  # d x_c / d r_c, relative to x_f
    c2 = 0.25 * (f1 * f1 * inv_f2_sq - PI_SQUARED_MINUS_4) * inv_f2 * w * w
    uc = uf + c1 * w  # dx_c/dt*, from Eq. 6

    r2 = r * r
    r3 = r2 * r
    kc_r2 = kc * r2
    m_axial = kc_r2 + bx * r3
    m_radial = kc_r2 + br * r3
    mu = mu_t / (1.0 - kc_r2 * mu_t)
    sin_gam, cos_gam = _sin_cos(gam)
    g_along = sin_gam * inv_fr2

    # Axial canopy equation minus its inertia of the forebody's acceleration.
    uc_sq = uc * uc
    drag_and_mass_flux = (
        -0.375 * cd * r2 * uc_sq + 2.0 * kc * r * w * (uf - uc) - 3.0 * bx * r2 * w * uc
    )
    rhs_axial = drag_and_mass_flux - bx * r3 * g_along - m_axial * c2
    rhs_radial = 0.75 * cr * r2 * uc_sq * sin_theta - (2.0 * kc * r + 3.0 * br * r2) * w * w

    a11 = -(1.0 + mu * m_axial)
    a12 = m_axial * c1
    # a12 tan_theta = m_axial f1 r / (2 f2^2): the determinant does not wait for the root.
    inv_det = 1.0 / (a11 * m_radial - 0.5 * m_axial * f1 * r * inv_f2_sq)
    force = (rhs_axial * m_radial - a12 * rhs_radial) * inv_det  # (3/8) f_x
    radial_acc = (a11 * rhs_radial - tan_theta * rhs_axial) * inv_det
    return force, radial_acc, mu, g_along, cos_gam, ok


@njit(inline="always", **JIT_OPTIONS)
def case_coefficients(p, mu_t, inv_fr2):
    """The :class:`Coefficients` of a case's parameters ``p`` (P_*)."""
    return Coefficients(p[P_K_C], p[P_C_D], p[P_C_R], p[P_B_X], p[P_B_R], p[P_X0], mu_t,
                        inv_fr2)


@njit(inline="always", **JIT_OPTIONS)
def rhs(y, p, mu_t, inv_fr2, dydt):
    """Derivatives of the state and the dimensionless line force f_x.

    Eqs. 2, 3 (in dimensionless form), 6 and 8-10 of [1]. The unknowns d2x_f/dt*2,
    d2r_c/dt*2 and f_x appear linearly: Eq. 2 gives d2x_f/dt*2 = sin(gamma)/Fr^2 -
    mu (3/8) f_x with mu = 1/(k_t - k_c r^2) (zero for infinite k_t), and the canopy's
    axial (Eq. 3, with Eq. 8 for d2x_c/dt*2) and radial (Eq. 9) equations leave a 2x2
    system in (3/8) f_x and d2r_c/dt*2 whose determinant is strictly negative.

    Returns (f_x, ok); ok is False where the cone-sphere geometry does not exist
    (a = x0 - pi r/2 <= r_c, or r_c <= 0).
    """
    force, radial_acc, mu, g_along, cos_gam, ok = opening_terms(
        y[Y_UF], y[Y_R], y[Y_W], y[Y_GAMMA], case_coefficients(p, mu_t, inv_fr2))
    if not ok:
        return np.nan, False
    uf = y[Y_UF]
    dydt[Y_XF] = uf
    dydt[Y_UF] = g_along - mu * force
    dydt[Y_R] = y[Y_W]
    dydt[Y_W] = radial_acc
    if inv_fr2 == 0.0:
        dydt[Y_GAMMA] = 0.0  # no gravity: a straight path, even as dx_f/dt* -> 0
    else:
        r = y[Y_R]
        dydt[Y_GAMMA] = inv_fr2 * cos_gam / ((1.0 + p[P_B_X] * (r * r * r) * mu_t) * uf)
    return force * (8.0 / 3.0), True


@njit(inline="always", **JIT_OPTIONS)
def held_constants(kc, bx, mu_t, r):
    """(mu, 1 / (1 + mu (k_c r^2 + B_x r^3))) of the canopy held at r_c = r
    (:func:`rhs_held`), constant over a held phase: the lanes keep them as rows. mu has
    the bits of :func:`opening_terms`'s at r_c = r (and, at r = 1, the unreefed held
    phase's bits: every product with r^2 = r^3 = 1 is exact)."""
    r2 = r * r
    kc_r2 = kc * r2
    mu = mu_t / (1.0 - kc_r2 * mu_t)
    return mu, 1.0 / (1.0 + mu * (kc_r2 + bx * (r2 * r)))


@njit(inline="always", **JIT_OPTIONS)
def held_terms(uf, gam, cd_r2, bx_r3, inv_mass, inv_fr2):
    """((3/8) f_x, sin(gamma)/Fr^2, cos(gamma)) of :func:`rhs_held` at (dx_f/dt*, gamma),
    the canopy held at r_c = r: ``cd_r2`` = C_D r^2, ``bx_r3`` = B_x r^3, ``inv_mass`` of
    :func:`held_constants` (inlined there, in the lane stages and in
    :func:`_band_forces`); sin(gamma)/Fr^2 and cos(gamma) have the bits of
    :func:`opening_terms`'s."""
    sin_gam, cos_gam = _sin_cos(gam)
    g_along = sin_gam * inv_fr2
    force = (0.375 * cd_r2 * uf * uf + bx_r3 * g_along) * inv_mass  # (3/8) f_x
    return force, g_along, cos_gam


@njit(**JIT_OPTIONS)
def rhs_held(y, p, mu_t, inv_fr2, dydt):
    """Derivatives of the state and f_x with the canopy held at full inflation: the
    continued mode's extension of [1] after r_c reaches 1; and, the same equations at the
    held radius r_c = r = y[Y_R] < 1, a canopy held at a reefed stage's radius r_r
    (PHASE_REEFED, docs/reefing.md s. 3): below, C_D, k_c and B_x become C_D r^2,
    k_c r^2 and B_x r^3 (the terms of Eqs. 2, 3 and 10 at r_c = r, dr_c/dt* = 0).

    Beyond the paper (which stops at r_c = 1). The canopy is held at r_c = 1,
    dr_c/dt* = d2r_c/dt*2 = 0: its radial equation (Eq. 9) no longer moves it but only
    says how much hoop tension the fabric takes, and the remaining system is x_f,
    dx_f/dt*, gamma. With r_c = 1 and no radial motion, Eq. 6 gives x_c = x_f - f2(1),
    so dx_c/dt* = dx_f/dt* = u and, from Eq. 8, d2x_c/dt*2 = d2x_f/dt*2 (f1 and f2 enter
    only through dr_c/dt*). The mass-flux terms of Eqs. 3 and 7 (all proportional to
    dr_c/dt*) vanish. With g = sin(gamma) / Fr^2 and F = (3/8) f_x:

    - Eq. 2 (forebody, divided by its mass ratio k_t - k_c):
      d2x_f/dt*2 = g - mu F,  mu = 1 / (k_t - k_c)  (0 for k_t = inf);
    - Eq. 3 (canopy, axial):  (k_c + B_x) d2x_c/dt*2 = k_c g + F - (3/8) C_D u^2.

    Putting d2x_c/dt*2 = d2x_f/dt*2 = g - mu F into the second:

        F (1 + mu (k_c + B_x)) = (3/8) C_D u^2 + B_x g,
        f_x = (C_D u^2 + (8/3) B_x g) / (1 + (k_c + B_x) / (k_t - k_c)).

    The apparent mass B_x is accelerated with the canopy but feels no gravity, hence its
    B_x g. Adding the two equations gives Eq. 7 at r_c = 1, dr_c/dt* = 0:
    (k_t - k_c) d2x_f/dt*2 = k_t g - (3/8) C_D u^2 - (k_c + B_x) d2x_c/dt*2. Eq. 10 is
    unchanged at r_c = 1: dgamma/dt* = cos(gamma) / (Fr^2 (1 + B_x / k_t) u).

    Steady limit: k_t = inf and no gravity give u = 1 for ever and f_x = C_D, the steady
    drag of the full canopy carried by the lines. A finite k_t decelerates the system
    (d2x_f/dt*2 = -mu F < 0 without gravity) and f_x falls with u^2.

    At r_c = r: f_x = (C_D r^2 u^2 + (8/3) B_x r^3 g) / (1 + (k_c r^2 + B_x r^3) /
    (k_t - k_c r^2)), dgamma/dt* = cos(gamma) / (Fr^2 (1 + B_x r^3 / k_t) u); k_t = inf
    and no gravity give the reefed stage's steady drag f_x = C_D r_r^2.

    Returns (f_x, True): the geometry at r_c <= 1 exists (checked by _validate).
    """
    bx = p[P_B_X]
    uf = y[Y_UF]
    gam = y[Y_GAMMA]
    r = y[Y_R]
    r2 = r * r
    bx_r3 = bx * (r2 * r)
    mu, inv_mass = held_constants(p[P_K_C], bx, mu_t, r)
    force, g_along, cos_gam = held_terms(uf, gam, p[P_C_D] * r2, bx_r3, inv_mass, inv_fr2)
    dydt[Y_XF] = uf
    dydt[Y_UF] = g_along - mu * force
    dydt[Y_R] = 0.0
    dydt[Y_W] = 0.0
    if inv_fr2 == 0.0:
        dydt[Y_GAMMA] = 0.0
    else:
        dydt[Y_GAMMA] = inv_fr2 * cos_gam / ((1.0 + bx_r3 * mu_t) * uf)
    return force * (8.0 / 3.0), True


@njit(inline="always", **JIT_OPTIONS)
def line_radial_force(r, u, fx, cr, x0):
    """The reefing line's radial force over q0 S_p of the canopy held at r_c = r
    (docs/reefing.md s. 3): Eq. 9 of [1] at dr_c/dt* = d2r_c/dt*2 = 0, whose remaining
    net outward force the line takes, f_r = 2 C_R r^2 u^2 sin(theta) - f_x tan(theta),
    a = x0 - pi r / 2, sin(theta) = r / a, tan(theta) = r / sqrt(a^2 - r^2); u = dx_f/dt*,
    f_x the held state's line force. The arithmetic of
    pipeline.physics.reefing.line_radial_force (which the kernel may not import)."""
    a = x0 - HALF_PI * r
    return 2.0 * cr * r * r * u * u * (r / a) - fx * (r / math.sqrt(a * a - r * r))


@njit(inline="always", **JIT_OPTIONS)
def model_rhs(y, model, dydt):
    """:func:`rhs` during the opening, :func:`rhs_held` once the canopy is held (at full
    inflation or at a reefed radius), for the case's :class:`Model`: the phase is y[Y_PHASE] of a scratch state row (a bare state
    of N_STATE values is the opening).

    Inlined by numba (inline="always") into the step helpers: compiled as a call of its
    own, it cost the paper mode 6-9 % of its run time (measured on 20,000 disk-gap-band
    cases, one thread), a phase argument threaded through the helpers as much.
    """
    if y.shape[0] > Y_PHASE and y[Y_PHASE] != PHASE_OPENING:
        return rhs_held(y, model.p, model.mu_t, model.inv_fr2, dydt)
    return rhs(y, model.p, model.mu_t, model.inv_fr2, dydt)


@njit(**JIT_OPTIONS)
def _validate(p):
    """Status of the inputs: ST_RUNNING if they are usable."""
    for i in range(N_BASE_PARAMS):
        if math.isnan(p[i]):
            return ST_INVALID_INPUT
    kt, kp, kc = p[P_K_T], p[P_K_P], p[P_K_C]
    r0 = p[P_R0]
    if not (0.0 < r0 < 1.0):
        return ST_INVALID_INPUT
    if kp < 0.0 or kc < 0.0 or kc > kp or not math.isfinite(kp):
        return ST_INVALID_INPUT
    # The forebody's mass m_f + m_p - m_ci must stay positive up to full inflation.
    if kt < kp or kt <= kc:
        return ST_INVALID_INPUT
    if p[P_C_D] < 0.0 or p[P_C_R] < 0.0 or p[P_B_X] < 0.0 or p[P_B_R] < 0.0:
        return ST_INVALID_INPUT
    if not (math.isfinite(p[P_C_D]) and math.isfinite(p[P_C_R])):
        return ST_INVALID_INPUT
    if not (math.isfinite(p[P_B_X]) and math.isfinite(p[P_B_R])):
        return ST_INVALID_INPUT
    if kc == 0.0 and p[P_B_X] == 0.0 and p[P_B_R] == 0.0:
        return ST_INVALID_INPUT  # a canopy without inertia: the 2x2 system is singular
    if not (p[P_FROUDE] > 0.0) or not (abs(p[P_GAMMA0]) < HALF_PI):
        return ST_INVALID_INPUT
    if not (p[P_DXDT0] > 0.0) or not math.isfinite(p[P_DRDT0]):
        return ST_INVALID_INPUT
    if not (p[P_RTOL] > 0.0 and p[P_ATOL] > 0.0 and p[P_T_MAX] > 0.0 and p[P_MAX_STEPS] >= 1.0):
        return ST_INVALID_INPUT
    if not (0.0 <= p[P_R_COLLAPSE] < r0) or not (0.0 <= p[P_U_STALL] < p[P_DXDT0]):
        return ST_INVALID_INPUT
    if not (p[P_X0] > 0.0 and math.isfinite(p[P_X0])):
        return ST_INVALID_INPUT
    if p[P_MODE] != MODE_PAPER and p[P_MODE] != MODE_CONTINUED:
        return ST_INVALID_INPUT
    if not (p[P_POST_INFLATION] >= 0.0 and math.isfinite(p[P_POST_INFLATION])):
        return ST_INVALID_INPUT
    # The reefed stages: given as 1..n, radii ascending in (r_collapse, 1] (a stage held at
    # or below the collapse radius would collapse at once), each with a release time.
    below = max(p[P_R_COLLAPSE], 0.0)
    ended = False
    for i in range(REEFED_STAGES):
        r = p[P_REEF_RADIUS + i]
        if math.isnan(r):
            ended = True
        elif ended or not (below < r <= 1.0) or math.isnan(p[P_DISREEF + i]):
            return ST_INVALID_INPUT
        else:
            below = r
    # The geometry must exist from r0 to full inflation: a(r) - r decreases with r.
    if p[P_X0] - (HALF_PI + 1.0) <= 0.0:
        return ST_GEOMETRY_IMPOSSIBLE
    return ST_RUNNING


# ---------------------------------------------------------------------------------------
# The Dormand-Prince step [2] and its dense output [4]: step-size control, the initial step,
# the dense output of a kept step (the stages themselves are computed in lanes, lane_step)
# ---------------------------------------------------------------------------------------
@njit(inline="always", **JIT_OPTIONS)
def _scale_down(x, y, shift):
    """(x / 2^shift, y 2^(-shift/5)) if x >= 2^shift, else (x, y); shift a constant."""
    if x >= 2.0**shift:
        return x * 2.0**-shift, y * 2.0 ** (-0.2 * shift)
    return x, y


@njit(inline="always", **JIT_OPTIONS)
def _scale_up(x, y, shift):
    """(x 2^shift, y 2^(shift/5)) if x 2^shift < 2, else (x, y); shift a constant."""
    if x < 2.0 ** (1.0 - shift):
        return x * 2.0**shift, y * 2.0 ** (0.2 * shift)
    return x, y


@njit(inline="always", **JIT_OPTIONS)
def _step_factor(err):
    """SAFETY err^(-1/5) to 1e-11 for 2^-18 <= err <= 2^11 (and that of the nearer bound
    outside), without a call: the step-size factor of the controller [3] before its
    clips. The binary exponent of err is taken off in steps of 8, 4, 2, 1 (above 1) and
    16, 8, 4, 2, 1 (below), leaving x in [1, 2)."""
    x = min(max(err, FACTOR_ERR_MIN), FACTOR_ERR_MAX)
    x, y = _scale_down(x, SAFETY, 8.0)
    x, y = _scale_down(x, y, 4.0)
    x, y = _scale_down(x, y, 2.0)
    x, y = _scale_down(x, y, 1.0)
    x, y = _scale_up(x, y, 16.0)
    x, y = _scale_up(x, y, 8.0)
    x, y = _scale_up(x, y, 4.0)
    x, y = _scale_up(x, y, 2.0)
    x, y = _scale_up(x, y, 1.0)
    s = 2.0 * x - 3.0
    poly = FR0 + s * (FR1 + s * (FR2 + s * (FR3 + s * (FR4 + s * (FR5 + s * (FR6 + s * (
        FR7 + s * (FR8 + s * (FR9 + s * (FR10 + s * (FR11 + s * FR12)))))))))))
    return y * poly


@njit(**STEP_JIT_OPTIONS)
def _initial_step(y, f0, model, work):
    """Initial step size, Hairer et al. [3] Sec. II.4, at the state y with derivatives f0
    (the case's tolerances; work's scratch rows)."""
    rtol, atol = model.p[P_RTOL], model.p[P_ATOL]
    y_tmp, f_tmp = work[W_Y_TMP], work[W_D_TMP]
    d0 = 0.0
    d1 = 0.0
    for i in range(N_STATE):
        scale = atol + rtol * abs(y[i])
        d0 += (y[i] / scale) ** 2
        d1 += (f0[i] / scale) ** 2
    d0 = math.sqrt(d0 / N_STATE)
    d1 = math.sqrt(d1 / N_STATE)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    for i in range(N_STATE):
        y_tmp[i] = y[i] + h0 * f0[i]
    _, ok = model_rhs(y_tmp, model, f_tmp)
    if not ok:
        return h0
    d2 = 0.0
    for i in range(N_STATE):
        scale = atol + rtol * abs(y[i])
        d2 += ((f_tmp[i] - f0[i]) / scale) ** 2
    d2 = math.sqrt(d2 / N_STATE) / h0
    if max(d1, d2) <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.2
    return min(100.0 * h0, h1)


@njit(**STEP_JIT_OPTIONS)
def _dense_eval(y_start, q, theta, out):
    for i in range(N_STATE):
        out[i] = y_start[i] + theta * (
            q[0, i] + theta * (q[1, i] + theta * (q[2, i] + theta * q[3, i]))
        )


@njit(inline="always", **JIT_OPTIONS)
def _dense_component(y, q, i, theta):
    """Component i of the dense output at theta (the arithmetic of :func:`_dense_eval`)."""
    return y[i] + theta * (q[0, i] + theta * (q[1, i] + theta * (q[2, i] + theta * q[3, i])))


@njit(**STEP_JIT_OPTIONS)
def _step_ready(p, run):
    """Whether the case takes another step (then its step size, cut at the end of the
    phase, is in run.h); if not, run.status says why."""
    if run.status != ST_RUNNING:
        return False
    if run.n_steps >= int(p[P_MAX_STEPS]):
        run.status = ST_STEP_LIMIT
        return False
    t = run.t
    t_stop = run.t_stop
    if t_stop - t <= 1e-12 * t_stop:
        run.status = run.stop_status
        return False
    h = min(run.h, t_stop - t)
    if not (h > 1e-13 * max(1.0, abs(t))):  # also catches a NaN step size
        run.status = run.last_failure
        return False
    run.h = h
    return True


@njit(**STEP_JIT_OPTIONS)
def _reject_step(run, lanes, l):
    """A step of lane l that fails (a stage off the geometry, a non-finite or too large
    error): a smaller step, and the failure that a step size underflow would report.
    Returns False for an accepted step."""
    err = lanes[LN_ERR * LANES + l]
    if lanes[LN_OK * LANES + l] != 1.0:
        # A stage left the cone-sphere geometry: a smaller step may stay inside it.
        run.last_failure = ST_GEOMETRY_IMPOSSIBLE
        run.h *= 0.25
    elif not math.isfinite(err):
        run.last_failure = ST_NON_FINITE
        run.h *= 0.1
    elif err > 1.0:
        run.last_failure = ST_STEP_SIZE_UNDERFLOW
        run.h *= max(FACTOR_MIN, _step_factor(err))
    else:
        return False
    run.n_rejected += 1.0
    return True


# ---------------------------------------------------------------------------------------
# Events and peak location on the dense output: terminal events, slack lines, the peak
# search, the history rows
# ---------------------------------------------------------------------------------------
@njit(**JIT_OPTIONS)
def _false_position(lo, hi, g_lo, g_hi):
    """The secant's zero between lo and hi, or the midpoint when it falls outside."""
    mid = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
    if not (lo < mid < hi):
        mid = 0.5 * (lo + hi)
    return mid


@njit(**JIT_OPTIONS)
def _illinois_update(lo, hi, g_lo, g_hi, mid, g_mid, side):
    """One bracket update of Illinois false position: the iterate mid (value g_mid)
    replaces the end on its side; an end kept twice in a row has its value halved.
    Returns (lo, hi, g_lo, g_hi, side)."""
    if (g_mid > 0.0) == (g_hi > 0.0):
        if side == 1:
            g_lo *= 0.5
        return lo, mid, g_lo, g_mid, 1
    if side == -1:
        g_hi *= 0.5
    return mid, hi, g_mid, g_hi, -1


@njit(**STEP_JIT_OPTIONS)
def _locate_event(y_start, q, index, level, y_tmp):
    """Smallest theta in (0, 1] with y[index](theta) = level on the dense output, given
    that the end of the step is on the far side of level (Illinois false position)."""
    _dense_eval(y_start, q, 1.0, y_tmp)
    lo, hi = 0.0, 1.0
    g_lo = y_start[index] - level
    g_hi = y_tmp[index] - level
    side = 0
    for _ in range(EVENT_ITERATIONS):
        if hi - lo <= 1e-15:
            break
        mid = _false_position(lo, hi, g_lo, g_hi)
        _dense_eval(y_start, q, mid, y_tmp)
        g_mid = y_tmp[index] - level
        if g_mid == 0.0:
            return mid
        lo, hi, g_lo, g_hi, side = _illinois_update(lo, hi, g_lo, g_hi, mid, g_mid, side)
    return hi


@njit(**STEP_JIT_OPTIONS)
def _terminal_event(y, y_new, q, p, r_target, y_tmp):
    """The earliest terminal event inside an accepted step from y to y_new (dense output
    q): the opening reaching its target radius (r_c = r_target: full inflation),
    collapse (r_c = p[P_R_COLLAPSE]) or stall (dx_f/dt* = p[P_U_STALL]); only the stall
    once the canopy is held (r_c stays exactly at its target).

    Returns (theta, status): the fraction of the step at the event (1 without one) and
    the status it sets (ST_RUNNING without one).
    """
    r_collapse, u_stall = p[P_R_COLLAPSE], p[P_U_STALL]
    theta_end = 1.0
    status = ST_RUNNING
    if y_new[Y_R] >= r_target and y[Y_R] < r_target:
        theta_end = _locate_event(y, q, Y_R, r_target, y_tmp)
        status = ST_INFLATED
    elif y_new[Y_R] <= r_collapse:
        theta_end = _locate_event(y, q, Y_R, r_collapse, y_tmp)
        status = ST_COLLAPSED
    if y_new[Y_UF] <= u_stall:
        theta_stall = _locate_event(y, q, Y_UF, u_stall, y_tmp)
        if theta_stall < theta_end:
            theta_end = theta_stall
            status = ST_STALLED
    return theta_end, status


@njit(**STEP_JIT_OPTIONS)
def _locate_slack(y, q, theta_hi, f_lo, f_hi, model, work):
    """Smallest theta in (0, theta_hi] with f_x = 0 on the dense output (y, q) of a step
    whose f_x is f_lo >= 0 at its start and f_hi < 0 at theta_hi (Illinois false
    position, as :func:`_locate_event`; f_x is not a state, so each iterate evaluates
    the model).

    Returns (theta, right-hand-side evaluations); f_x <= 0 there, to round-off.
    """
    y_tmp, d_tmp = work[W_Y_TMP], work[W_D_TMP]
    lo, hi = 0.0, theta_hi
    g_lo, g_hi = f_lo, f_hi
    side = 0
    n_eval = 0
    for _ in range(EVENT_ITERATIONS):
        if hi - lo <= 1e-15:
            break
        mid = _false_position(lo, hi, g_lo, g_hi)
        _dense_eval(y, q, mid, y_tmp)
        g_mid, ok = model_rhs(y_tmp, model, d_tmp)
        n_eval += 1
        if not ok:
            g_mid = -np.inf
        if g_mid == 0.0:
            return mid, n_eval
        lo, hi, g_lo, g_hi, side = _illinois_update(lo, hi, g_lo, g_hi, mid, g_mid, side)
    return hi, n_eval


@njit(**STEP_JIT_OPTIONS)
def _fx_at(t, step_a, step_b, model, work):
    """f_x at time t on the dense output of step a (:class:`Dense`) or step b after it
    (of no length: none)."""
    y_tmp = work[W_Y_TMP]
    if t < step_b.t or step_b.h <= 0.0:
        _dense_eval(step_a.y, step_a.q, (t - step_a.t) / step_a.h, y_tmp)
    else:
        _dense_eval(step_b.y, step_b.q, (t - step_b.t) / step_b.h, y_tmp)
    fx, ok = model_rhs(y_tmp, model, work[W_D_TMP])
    if not ok:
        return -np.inf
    return fx


@njit(**STEP_JIT_OPTIONS)
def _refine_peak(lo, hi, step_a, step_b, model, work):
    """Golden-section search for the maximum of f_x on [lo, hi] (a bracket: an interior
    sample is at least as large as both ends) on the dense output of steps a and b
    (:func:`_fx_at`). Returns (t, f_x, evaluations)."""
    x1 = hi - GOLDEN * (hi - lo)
    x2 = lo + GOLDEN * (hi - lo)
    f1 = _fx_at(x1, step_a, step_b, model, work)
    f2 = _fx_at(x2, step_a, step_b, model, work)
    n_eval = 2
    for _ in range(PEAK_ITERATIONS):
        if hi - lo <= 4e-16 * max(1.0, abs(hi)):
            break
        if f1 >= f2:
            hi = x2
            x2 = x1
            f2 = f1
            x1 = hi - GOLDEN * (hi - lo)
            f1 = _fx_at(x1, step_a, step_b, model, work)
        else:
            lo = x1
            x1 = x2
            f1 = f2
            x2 = lo + GOLDEN * (hi - lo)
            f2 = _fx_at(x2, step_a, step_b, model, work)
        n_eval += 1
    if f1 >= f2:
        return x1, f1, n_eval
    return x2, f2, n_eval


@njit(**STEP_JIT_OPTIONS)
def _track_peak(run, theta_end, fx_end, fx_mid, step, prev, model, work):
    """Peak search of f_x over one accepted step (:class:`Dense`) cut at theta_end, its
    samples and the phase's highest in the run record (t0, f0, t1, f1, best_t, best_f).

    f_x is sampled at the middle of the (possibly truncated) step and at its end
    (``fx_end``); ``fx_mid`` is f_x at the middle when the step computed it (NaN: not,
    for a step cut at an event); (t1, f1) is the latest sample before them and (t0, f0)
    the one before that. A sample larger than both neighbours brackets a peak, refined by
    golden section on the dense output of this step and the previous one (``prev``).

    Returns the right-hand-side evaluations.
    """
    t_end = step.t + theta_end * step.h
    t_mid = step.t + 0.5 * theta_end * step.h
    n_rhs = 1
    if math.isnan(fx_mid):
        y_tmp = work[W_Y_TMP]
        _dense_eval(step.y, step.q, 0.5 * theta_end, y_tmp)
        fx_mid, ok = model_rhs(y_tmp, model, work[W_D_TMP])
        if not ok:
            fx_mid = -np.inf
    t0, f0, t1, f1, best_t, best_f = run.t0, run.f0, run.t1, run.f1, run.best_t, run.best_f
    for sample in range(2):
        t2 = t_mid if sample == 0 else t_end
        f2 = fx_mid if sample == 0 else fx_end
        if f1 >= f0 and f1 > f2 and f1 > best_f - 1e-12 * abs(best_f) and t1 > 0.0:
            tp, fp, n_eval = _refine_peak(t0, t2, prev, step, model, work)
            n_rhs += n_eval
            if fp < f1:  # the sample itself is the best estimate
                tp, fp = t1, f1
            if fp > best_f:
                best_t, best_f = tp, fp
        t0, f0 = t1, f1
        t1, f1 = t2, f2
    if f1 > best_f:  # the end of the integration, or a rising sample
        best_t, best_f = t1, f1
    run.t0, run.f0, run.t1, run.f1, run.best_t, run.best_f = t0, f0, t1, f1, best_t, best_f
    return n_rhs


@njit(**STEP_JIT_OPTIONS)
def _record_history(grid, i_grid, step, t_end, model, hist, work, stage):
    """History rows for the grid points from i_grid up to t_end, on the dense output of
    the step (:class:`Dense`), with the phase step.y[Y_PHASE] and the ``stage``.
    Returns (next grid index, right-hand-side evaluations)."""
    y_tmp, d_tmp = work[W_Y_TMP], work[W_D_TMP]
    n_rhs = 0
    while i_grid < grid.shape[0] and grid[i_grid] <= t_end:
        _dense_eval(step.y, step.q, (grid[i_grid] - step.t) / step.h, y_tmp)
        fx_grid, _ = model_rhs(y_tmp, model, d_tmp)
        n_rhs += 1
        row = hist[i_grid]
        row[H_T] = grid[i_grid]
        for i in range(N_STATE):
            row[H_STATE + i] = y_tmp[i]
        row[H_FX] = fx_grid
        row[H_PHASE] = step.y[Y_PHASE]
        row[H_STAGE] = stage
        i_grid += 1
    return i_grid, n_rhs


# ---------------------------------------------------------------------------------------
# Lanes: the stages of LANES cases side by side
# ---------------------------------------------------------------------------------------
# The stages of a step, its error norm and its dense output are computed for LANES cases
# at once, each with its own state, step size and coefficients, in a structure of arrays:
# row r of a lane array holds entry r of every lane (lanes[r * LANES + l]), so that the
# loops over lanes compile to vector instructions (straight-line code, every row at a
# constant offset of one array, which the vectoriser can tell apart). All that branches
# per case (acceptance, events, the peak search, histories, bands, the phase switch)
# runs lane by lane in scalar code. A lane's arithmetic never reads another lane's, so a
# case gives the same bits in any lane, beside any other cases, for any thread count.
LANES = 8
LN_Y = 0                       # the state at the start of the step (N_STATE rows)
LN_K = LN_Y + N_STATE          # stage s, component i: row LN_K + N_STATE s + i
LN_Y_NEW = LN_K + 7 * N_STATE  # the fifth-order solution (stage 7's point)
LN_Q = LN_Y_NEW + N_STATE      # dense output q[j, i]: row LN_Q + N_STATE j + i
LN_H = LN_Q + 4 * N_STATE      # step size
LN_HELD = LN_H + 1             # 1.0 while the canopy is held (rhs_held), else 0.0
LN_FX_NEW = LN_H + 2           # f_x at the fifth-order solution
LN_OK = LN_H + 3               # 1.0 if every stage had the cone-sphere geometry
LN_ERR = LN_H + 4              # the scaled RMS norm of the error estimate
LN_FX_MID = LN_H + 5           # f_x at the middle of the step (-inf off the geometry)
# The case's coefficients, copied in with its state.
LN_KC, LN_CD, LN_CR, LN_BX, LN_BR, LN_X0, LN_MU_T, LN_INV_FR2, LN_RTOL, LN_ATOL = range(
    LN_H + 6, LN_H + 16)
# The case's run between steps (the run record's fields that an ordinary step changes) and its
# limits, for lane_advance; LN_FAST 1.0 where lane_advance may take the case's ordinary
# steps (in a batch; a case integrated on its own takes every step on the scalar side,
# which gives the same bits). LN_FX_START, LN_FX_Q1, LN_FX_Q3: f_x at theta = 0, 1/4 and
# 3/4 of the step, with LN_FX_MID and LN_FX_NEW the force samples of a case recording
# bands (lane_quarter_forces). LN_HELD_MU, LN_HELD_INV_MASS: held_constants. LN_R_TARGET:
# the phase's target radius (run record r_target). LN_HELD_CD_R2, LN_HELD_BX_R3: C_D r^2
# and B_x r^3 at r = r_target, the held force's (rhs_held's bits: a held r_c is r_target's),
# once per phase rather than in every stage of every step.
(
    LN_T, LN_T_PREV, LN_H_PREV, LN_T0, LN_F0, LN_T1, LN_F1, LN_BEST_T, LN_BEST_F,
    LN_N_STEPS, LN_N_REJECTED, LN_N_RHS, LN_LAST_FAILURE, LN_T_STOP, LN_MAX_STEPS,
    LN_R_COLLAPSE, LN_U_STALL, LN_FAST, LN_ATTENTION, LN_FX_START, LN_FX_Q1, LN_FX_Q3,
    LN_HELD_MU, LN_HELD_INV_MASS, LN_R_TARGET, LN_HELD_CD_R2, LN_HELD_BX_R3,
) = range(LN_H + 16, LN_H + 43)
LN_Y_PREV = LN_H + 43          # the previous step's start and dense output (the peak
LN_Q_PREV = LN_Y_PREV + N_STATE  # search brackets across two steps)
N_LANE_ROWS = LN_Q_PREV + 4 * N_STATE
# What a lane needs of the scalar side after lane_advance (row LN_ATTENTION): nothing
# (its step was ordinary, and the next one is ready), the step to finish (an event, the
# lines going slack, a peak bracketed, or a case recording on grids), or the case's end
# to settle before its next step (the step limit, the end of the phase, a step size
# underflow).
ATTEND_NONE, ATTEND_FINISH, ATTEND_END = 0.0, 1.0, 2.0
# Row LN_OK of a lane whose step lane_advance took (an ordinary step).
LANE_ORDINARY = 2.0
# The case's parameters (P_*) copied into lanes, and their rows.
LANE_PARAM_SLOT = np.array([P_K_C, P_C_D, P_C_R, P_B_X, P_B_R, P_X0, P_RTOL, P_ATOL,
                            P_R_COLLAPSE, P_U_STALL], dtype=np.int64)
LANE_PARAM_ROW = np.array([LN_KC, LN_CD, LN_CR, LN_BX, LN_BR, LN_X0, LN_RTOL, LN_ATOL,
                           LN_R_COLLAPSE, LN_U_STALL], dtype=np.int64)
N_LANE_PARAMS = LANE_PARAM_SLOT.shape[0]


@njit(inline="always", **JIT_OPTIONS)
def _stage_point(lanes, l, i, h, s):
    """Component i of the point of stage s + 1 (s = 1..6) in lane l: y + h sum_j A[s, j]
    k_j; s = 6 gives the fifth-order solution. s is a constant wherever this is inlined,
    so that the branches fold away."""
    y = lanes[(LN_Y + i) * LANES + l]
    k0 = lanes[(LN_K + i) * LANES + l]
    if s == 1:
        return y + h * (A21 * k0)
    k1 = lanes[(LN_K + N_STATE + i) * LANES + l]
    if s == 2:
        return y + h * (A31 * k0 + A32 * k1)
    k2 = lanes[(LN_K + 2 * N_STATE + i) * LANES + l]
    if s == 3:
        return y + h * (A41 * k0 + A42 * k1 + A43 * k2)
    k3 = lanes[(LN_K + 3 * N_STATE + i) * LANES + l]
    if s == 4:
        return y + h * (A51 * k0 + A52 * k1 + A53 * k2 + A54 * k3)
    k4 = lanes[(LN_K + 4 * N_STATE + i) * LANES + l]
    if s == 5:
        return y + h * (A61 * k0 + A62 * k1 + A63 * k2 + A64 * k3 + A65 * k4)
    k5 = lanes[(LN_K + 5 * N_STATE + i) * LANES + l]
    return y + h * (A71 * k0 + A73 * k2 + A74 * k3 + A75 * k4 + A76 * k5)


@njit(inline="always", **JIT_OPTIONS)
def _lane_model(lanes, l, uf, r, w, gam):
    """:func:`model_rhs` in lane l at (dx_f/dt*, r_c, dr_c/dt*, gamma), branch-free (both
    phases' forces, one selected): (d2x_f/dt*2, d2r_c/dt*2, dgamma/dt*, f_x, ok), with
    the bits of :func:`rhs` (opening) or :func:`rhs_held` (held: r_c is exactly the held
    radius there, 1 or a reefed r_r, whose C_D r^2 and B_x r^3 the lane holds, and the
    shared terms of the two have the same bits)."""
    kc = lanes[LN_KC * LANES + l]
    cd = lanes[LN_CD * LANES + l]
    bx = lanes[LN_BX * LANES + l]
    mu_t = lanes[LN_MU_T * LANES + l]
    inv_fr2 = lanes[LN_INV_FR2 * LANES + l]
    force, radial_acc, mu, g_along, cos_gam, ok = opening_terms(
        uf, r, w, gam, Coefficients(kc, cd, lanes[LN_CR * LANES + l], bx,
                                    lanes[LN_BR * LANES + l], lanes[LN_X0 * LANES + l], mu_t,
                                    inv_fr2))
    held_force, _, _ = held_terms(uf, gam, lanes[LN_HELD_CD_R2 * LANES + l],
                                  lanes[LN_HELD_BX_R3 * LANES + l],
                                  lanes[LN_HELD_INV_MASS * LANES + l], inv_fr2)
    held = lanes[LN_HELD * LANES + l] == 1.0
    if held:
        force = held_force
        mu = lanes[LN_HELD_MU * LANES + l]
        radial_acc = 0.0
        ok = True
    gamma_rate = inv_fr2 * cos_gam / ((1.0 + bx * (r * r * r) * mu_t) * uf)
    if inv_fr2 == 0.0:
        gamma_rate = 0.0  # no gravity: a straight path, even as dx_f/dt* -> 0
    return g_along - mu * force, radial_acc, gamma_rate, force * (8.0 / 3.0), ok


@njit(inline="always", **JIT_OPTIONS)
def _lane_stage(lanes, s):
    """Stage s + 1 (s = 1..6) of every lane: its derivatives into k[s] and its geometry
    flag into LN_OK; at s = 6 also the fifth-order solution and f_x there (FSAL)."""
    row = LN_K + N_STATE * s
    for l in range(LANES):
        h = lanes[LN_H * LANES + l]
        uf = _stage_point(lanes, l, Y_UF, h, s)
        r = _stage_point(lanes, l, Y_R, h, s)
        w = _stage_point(lanes, l, Y_W, h, s)
        gam = _stage_point(lanes, l, Y_GAMMA, h, s)
        uf_rate, w_rate, gamma_rate, fx, ok = _lane_model(lanes, l, uf, r, w, gam)
        if s == 6:
            lanes[(LN_Y_NEW + Y_XF) * LANES + l] = _stage_point(lanes, l, Y_XF, h, s)
            lanes[(LN_Y_NEW + Y_UF) * LANES + l] = uf
            lanes[(LN_Y_NEW + Y_R) * LANES + l] = r
            lanes[(LN_Y_NEW + Y_W) * LANES + l] = w
            lanes[(LN_Y_NEW + Y_GAMMA) * LANES + l] = gam
            lanes[LN_FX_NEW * LANES + l] = fx
        lanes[(row + Y_XF) * LANES + l] = uf
        lanes[(row + Y_UF) * LANES + l] = uf_rate
        lanes[(row + Y_R) * LANES + l] = w
        lanes[(row + Y_W) * LANES + l] = w_rate
        lanes[(row + Y_GAMMA) * LANES + l] = gamma_rate
        flag = 1.0 if ok else 0.0
        if s == 1:
            lanes[LN_OK * LANES + l] = flag
        else:
            lanes[LN_OK * LANES + l] *= flag


@njit(inline="always", **JIT_OPTIONS)
def _error_term(lanes, l, i, h, rtol, atol):
    """The square of component i's local error over its scale, atol + rtol max(|y|,
    |y_new|): fifth- minus fourth-order solution, h sum_s E_s k_s."""
    err = h * (E1 * lanes[(LN_K + i) * LANES + l]
               + E3 * lanes[(LN_K + 2 * N_STATE + i) * LANES + l]
               + E4 * lanes[(LN_K + 3 * N_STATE + i) * LANES + l]
               + E5 * lanes[(LN_K + 4 * N_STATE + i) * LANES + l]
               + E6 * lanes[(LN_K + 5 * N_STATE + i) * LANES + l]
               + E7 * lanes[(LN_K + 6 * N_STATE + i) * LANES + l])
    scale = atol + rtol * max(abs(lanes[(LN_Y + i) * LANES + l]),
                              abs(lanes[(LN_Y_NEW + i) * LANES + l]))
    ratio = err / scale
    return ratio * ratio


@njit(inline="always", **JIT_OPTIONS)
def _dense_row(lanes, l, i, h):
    """q[j, i] = h sum_s k[s, i] P[s, j] (without the zeros of P) into the lane's dense
    output; returns component i at the middle of the step (the bits of _dense_eval)."""
    k0 = lanes[(LN_K + i) * LANES + l]
    k2 = lanes[(LN_K + 2 * N_STATE + i) * LANES + l]
    k3 = lanes[(LN_K + 3 * N_STATE + i) * LANES + l]
    k4 = lanes[(LN_K + 4 * N_STATE + i) * LANES + l]
    k5 = lanes[(LN_K + 5 * N_STATE + i) * LANES + l]
    k6 = lanes[(LN_K + 6 * N_STATE + i) * LANES + l]
    q0 = h * k0
    q1 = h * (P12 * k0 + P32 * k2 + P42 * k3 + P52 * k4 + P62 * k5 + P72 * k6)
    q2 = h * (P13 * k0 + P33 * k2 + P43 * k3 + P53 * k4 + P63 * k5 + P73 * k6)
    q3 = h * (P14 * k0 + P34 * k2 + P44 * k3 + P54 * k4 + P64 * k5 + P74 * k6)
    lanes[(LN_Q + i) * LANES + l] = q0
    lanes[(LN_Q + N_STATE + i) * LANES + l] = q1
    lanes[(LN_Q + 2 * N_STATE + i) * LANES + l] = q2
    lanes[(LN_Q + 3 * N_STATE + i) * LANES + l] = q3
    return lanes[(LN_Y + i) * LANES + l] + 0.5 * (q0 + 0.5 * (q1 + 0.5 * (q2 + 0.5 * q3)))


@njit(**STEP_JIT_OPTIONS)
def lane_step(lanes):
    """One Dormand-Prince step [2] of every lane from its y, k[0] (first stage, FSAL) and
    h: stages 2-7, the fifth-order solution and f_x there, the geometry flag, the error
    norm, the dense output [4] and f_x at the middle of the step (for the peak search).
    The state of a lane that holds no case is arbitrary: its numbers are never read."""
    _lane_stage(lanes, 1)
    _lane_stage(lanes, 2)
    _lane_stage(lanes, 3)
    _lane_stage(lanes, 4)
    _lane_stage(lanes, 5)
    _lane_stage(lanes, 6)
    for l in range(LANES):
        h = lanes[LN_H * LANES + l]
        rtol = lanes[LN_RTOL * LANES + l]
        atol = lanes[LN_ATOL * LANES + l]
        total = (_error_term(lanes, l, 0, h, rtol, atol) + _error_term(lanes, l, 1, h, rtol, atol)
                 + _error_term(lanes, l, 2, h, rtol, atol)
                 + _error_term(lanes, l, 3, h, rtol, atol)
                 + _error_term(lanes, l, 4, h, rtol, atol))
        lanes[LN_ERR * LANES + l] = math.sqrt(total / N_STATE)
        _dense_row(lanes, l, Y_XF, h)
        uf = _dense_row(lanes, l, Y_UF, h)
        r = _dense_row(lanes, l, Y_R, h)
        w = _dense_row(lanes, l, Y_W, h)
        gam = _dense_row(lanes, l, Y_GAMMA, h)
        _, _, _, fx, ok = _lane_model(lanes, l, uf, r, w, gam)
        lanes[LN_FX_MID * LANES + l] = fx if ok else -np.inf


@njit(inline="always", **JIT_OPTIONS)
def _dense_at(lanes, l, i, theta):
    """Component i of lane l's dense output at theta (the arithmetic of _dense_eval)."""
    return lanes[(LN_Y + i) * LANES + l] + theta * (
        lanes[(LN_Q + i) * LANES + l] + theta * (
            lanes[(LN_Q + N_STATE + i) * LANES + l] + theta * (
                lanes[(LN_Q + 2 * N_STATE + i) * LANES + l]
                + theta * lanes[(LN_Q + 3 * N_STATE + i) * LANES + l])))


@njit(inline="always", **JIT_OPTIONS)
def _lane_force_at(lanes, l, theta):
    """f_x of lane l on its dense output at theta, NaN off the geometry."""
    uf = _dense_at(lanes, l, Y_UF, theta)
    r = _dense_at(lanes, l, Y_R, theta)
    w = _dense_at(lanes, l, Y_W, theta)
    gam = _dense_at(lanes, l, Y_GAMMA, theta)
    _, _, _, fx, ok = _lane_model(lanes, l, uf, r, w, gam)
    return fx if ok else np.nan


@njit(**STEP_JIT_OPTIONS)
def lane_quarter_forces(lanes):
    """After :func:`lane_step`, the force samples of every lane's step for its band
    values (W_FORCES): f_x at its start (the latest peak-search sample, the model at the
    step's starting state) and, on the dense output, at theta = 1/4 and 3/4."""
    for l in range(LANES):
        lanes[LN_FX_START * LANES + l] = lanes[LN_F1 * LANES + l]
        lanes[LN_FX_Q1 * LANES + l] = _lane_force_at(lanes, l, 0.25)
        lanes[LN_FX_Q3 * LANES + l] = _lane_force_at(lanes, l, 0.75)


@njit(**STEP_JIT_OPTIONS)
def _lane_force_samples(lanes, l, forces):
    """The force samples of lane l's step (lane_quarter_forces) into ``forces``."""
    forces[0] = lanes[LN_FX_START * LANES + l]
    forces[1] = lanes[LN_FX_Q1 * LANES + l]
    forces[2] = lanes[LN_FX_MID * LANES + l]
    forces[3] = lanes[LN_FX_Q3 * LANES + l]
    forces[4] = lanes[LN_FX_NEW * LANES + l]


@njit(**STEP_JIT_OPTIONS)
def load_lane(lanes, l, p, run, work, fast):
    """Lane l takes the case's state, first stage, previous step, run, coefficients and
    limits; ``fast``: whether lane_advance may take its ordinary steps."""
    for i in range(N_STATE):
        lanes[(LN_Y + i) * LANES + l] = work[W_Y, i]
        lanes[(LN_K + i) * LANES + l] = work[W_K_FIRST, i]
        lanes[(LN_Y_PREV + i) * LANES + l] = work[W_Y_PREV, i]
        for j in range(4):
            lanes[(LN_Q_PREV + N_STATE * j + i) * LANES + l] = work[W_Q_PREV + j, i]
    _run_to_lane(run, lanes, l)
    for e in range(N_LANE_PARAMS):
        lanes[LANE_PARAM_ROW[e] * LANES + l] = p[LANE_PARAM_SLOT[e]]
    lanes[LN_HELD * LANES + l] = 0.0 if run.phase == PHASE_OPENING else 1.0
    lanes[LN_MU_T * LANES + l] = run.mu_t
    lanes[LN_INV_FR2 * LANES + l] = run.inv_fr2
    lanes[LN_T_STOP * LANES + l] = run.t_stop
    lanes[LN_R_TARGET * LANES + l] = run.r_target
    lanes[LN_MAX_STEPS * LANES + l] = float(int(p[P_MAX_STEPS]))
    # A canopy held at a reefed radius takes every step on the scalar side, which samples
    # the reefing line's force at each step's end (_step_finish).
    lanes[LN_FAST * LANES + l] = 1.0 if fast and run.phase != PHASE_REEFED else 0.0
    r = run.r_target
    lanes[LN_HELD_MU * LANES + l], lanes[LN_HELD_INV_MASS * LANES + l] = held_constants(
        p[P_K_C], p[P_B_X], run.mu_t, r)
    lanes[LN_HELD_CD_R2 * LANES + l] = p[P_C_D] * (r * r)
    lanes[LN_HELD_BX_R3 * LANES + l] = p[P_B_X] * (r * r * r)
    lanes[LN_ATTENTION * LANES + l] = ATTEND_NONE


@njit(inline="always", **JIT_OPTIONS)
def _run_to_lane(run, lanes, l):
    """The run record's fields that an ordinary step changes into lane l's rows."""
    lanes[LN_T * LANES + l] = run.t
    lanes[LN_H * LANES + l] = run.h
    lanes[LN_T_PREV * LANES + l] = run.t_prev
    lanes[LN_H_PREV * LANES + l] = run.h_prev
    lanes[LN_T0 * LANES + l] = run.t0
    lanes[LN_F0 * LANES + l] = run.f0
    lanes[LN_T1 * LANES + l] = run.t1
    lanes[LN_F1 * LANES + l] = run.f1
    lanes[LN_BEST_T * LANES + l] = run.best_t
    lanes[LN_BEST_F * LANES + l] = run.best_f
    lanes[LN_N_STEPS * LANES + l] = run.n_steps
    lanes[LN_N_REJECTED * LANES + l] = run.n_rejected
    lanes[LN_N_RHS * LANES + l] = run.n_rhs
    lanes[LN_LAST_FAILURE * LANES + l] = float(run.last_failure)


@njit(inline="always", **JIT_OPTIONS)
def _lane_to_record(lanes, l, run):
    """:func:`_run_to_lane` back: lane l's rows into the run record."""
    run.t = lanes[LN_T * LANES + l]
    run.h = lanes[LN_H * LANES + l]
    run.t_prev = lanes[LN_T_PREV * LANES + l]
    run.h_prev = lanes[LN_H_PREV * LANES + l]
    run.t0 = lanes[LN_T0 * LANES + l]
    run.f0 = lanes[LN_F0 * LANES + l]
    run.t1 = lanes[LN_T1 * LANES + l]
    run.f1 = lanes[LN_F1 * LANES + l]
    run.best_t = lanes[LN_BEST_T * LANES + l]
    run.best_f = lanes[LN_BEST_F * LANES + l]
    run.n_steps = lanes[LN_N_STEPS * LANES + l]
    run.n_rejected = lanes[LN_N_REJECTED * LANES + l]
    run.n_rhs = lanes[LN_N_RHS * LANES + l]
    run.last_failure = int(lanes[LN_LAST_FAILURE * LANES + l])


@njit(**STEP_JIT_OPTIONS)
def _lane_to_run(lanes, l, run, work):
    """The case's state, first stage, previous step and run back from lane l (after
    lane_advance has taken steps of its own)."""
    for i in range(N_STATE):
        work[W_Y, i] = lanes[(LN_Y + i) * LANES + l]
        work[W_K_FIRST, i] = lanes[(LN_K + i) * LANES + l]
        work[W_Y_PREV, i] = lanes[(LN_Y_PREV + i) * LANES + l]
        for j in range(4):
            work[W_Q_PREV + j, i] = lanes[(LN_Q_PREV + N_STATE * j + i) * LANES + l]
    _lane_to_record(lanes, l, run)


@njit(inline="always", **JIT_OPTIONS)
def _keep_if(lanes, row, l, take, value):
    """lanes[row, l] = value where ``take``, unchanged elsewhere (a select)."""
    old = lanes[row * LANES + l]
    lanes[row * LANES + l] = value if take else old


@njit(inline="always", **JIT_OPTIONS)
def _advance_component(lanes, l, i, take):
    """Where ``take``, component i of lane l moves on a step: the step's start and dense
    output become the previous step's, the fifth-order solution the state, and the last
    stage the first (FSAL)."""
    _keep_if(lanes, LN_Y_PREV + i, l, take, lanes[(LN_Y + i) * LANES + l])
    _keep_if(lanes, LN_Y + i, l, take, lanes[(LN_Y_NEW + i) * LANES + l])
    _keep_if(lanes, LN_K + i, l, take, lanes[(LN_K + 6 * N_STATE + i) * LANES + l])
    for j in range(4):
        _keep_if(lanes, LN_Q_PREV + N_STATE * j + i, l, take,
                 lanes[(LN_Q + N_STATE * j + i) * LANES + l])


@njit(**STEP_JIT_OPTIONS)
def lane_advance(lanes):
    """After :func:`lane_step`, the ordinary outcomes of every lane's step, branch-free:
    a rejected step (a smaller step size) or an accepted one with no event, no slack
    lines and no peak bracketed in it (the peak-search samples moved on, the state
    advanced, the next step size chosen); then the next step's checks. Every other
    outcome, and every step of a lane that is not fast, is left untouched for the scalar
    side (row LN_ATTENTION). The arithmetic is that of :func:`_step_finish` and
    :func:`_step_ready`, which give the same bits."""
    for l in range(LANES):
        fast = lanes[LN_FAST * LANES + l] == 1.0
        ok = lanes[LN_OK * LANES + l] == 1.0
        err = lanes[LN_ERR * LANES + l]
        h = lanes[LN_H * LANES + l]
        t = lanes[LN_T * LANES + l]
        finite = math.isfinite(err)
        accepted = ok & finite & (err <= 1.0)
        factor = _step_factor(err)
        h_rejected = h * max(FACTOR_MIN, factor)
        failure = float(ST_STEP_SIZE_UNDERFLOW)
        if not finite:
            h_rejected = h * 0.1
            failure = float(ST_NON_FINITE)
        if not ok:
            h_rejected = h * 0.25
            failure = float(ST_GEOMETRY_IMPOSSIBLE)

        r_new = lanes[(LN_Y_NEW + Y_R) * LANES + l]
        fx_new = lanes[LN_FX_NEW * LANES + l]
        fx_mid = lanes[LN_FX_MID * LANES + l]
        r_target = lanes[LN_R_TARGET * LANES + l]
        event = (((r_new >= r_target) & (lanes[(LN_Y + Y_R) * LANES + l] < r_target))
                 | (r_new <= lanes[LN_R_COLLAPSE * LANES + l])
                 | (lanes[(LN_Y_NEW + Y_UF) * LANES + l] <= lanes[LN_U_STALL * LANES + l]))
        slack = (fx_new < 0.0) & math.isfinite(fx_new)
        f0 = lanes[LN_F0 * LANES + l]
        t1 = lanes[LN_T1 * LANES + l]
        f1 = lanes[LN_F1 * LANES + l]
        best_f = lanes[LN_BEST_F * LANES + l]
        t_mid = t + 0.5 * h
        t_end = t + h
        above = best_f - 1e-12 * abs(best_f)
        bracket = (((f1 >= f0) & (f1 > fx_mid) & (f1 > above) & (t1 > 0.0))
                   | ((fx_mid >= f1) & (fx_mid > fx_new) & (fx_mid > above) & (t_mid > 0.0)))
        ordinary = fast & accepted & (not (event | slack | bracket))
        rejected = fast & (not accepted)

        n_steps = lanes[LN_N_STEPS * LANES + l] + (1.0 if ordinary else 0.0)
        t_next = t_end if ordinary else t
        h_next = h * (FACTOR_MAX if err == 0.0 else min(FACTOR_MAX, factor))
        h_next = h_rejected if rejected else h_next
        t_stop = lanes[LN_T_STOP * LANES + l]
        h_cut = min(h_next, t_stop - t_next)
        ends = ((n_steps >= lanes[LN_MAX_STEPS * LANES + l]) | (t_stop - t_next <= 1e-12 * t_stop)
                | (not (h_cut > 1e-13 * max(1.0, abs(t_next)))))
        moved = ordinary | rejected
        attention = ATTEND_FINISH
        if moved:
            attention = ATTEND_END if ends else ATTEND_NONE
        lanes[LN_ATTENTION * LANES + l] = attention
        _keep_if(lanes, LN_H, l, moved, h_next if ends else h_cut)
        _keep_if(lanes, LN_N_STEPS, l, ordinary, n_steps)
        _keep_if(lanes, LN_N_RHS, l, moved, lanes[LN_N_RHS * LANES + l]
                 + (7.0 if ordinary else 6.0))
        _keep_if(lanes, LN_N_REJECTED, l, rejected, lanes[LN_N_REJECTED * LANES + l] + 1.0)
        _keep_if(lanes, LN_LAST_FAILURE, l, moved,
                 failure if rejected else float(ST_STEP_SIZE_UNDERFLOW))
        # The peak search's samples: the middle and the end of the step.
        _keep_if(lanes, LN_T0, l, ordinary, t_mid)
        _keep_if(lanes, LN_F0, l, ordinary, fx_mid)
        _keep_if(lanes, LN_T1, l, ordinary, t_end)
        _keep_if(lanes, LN_F1, l, ordinary, fx_new)
        higher = ordinary & (fx_new > best_f)
        _keep_if(lanes, LN_BEST_T, l, higher, t_end)
        _keep_if(lanes, LN_BEST_F, l, higher, fx_new)
        _keep_if(lanes, LN_T_PREV, l, ordinary, t)
        _keep_if(lanes, LN_H_PREV, l, ordinary, h)
        _keep_if(lanes, LN_T, l, ordinary, t_end)
        for i in (Y_XF, Y_UF, Y_R, Y_W, Y_GAMMA):  # unrolled: constant rows
            _advance_component(lanes, l, i, ordinary)
        # Ordinary lanes marked (the geometry flag is no longer needed) for the scalar
        # side, which records such a step on grids.
        lanes[LN_OK * LANES + l] = LANE_ORDINARY if ordinary else lanes[LN_OK * LANES + l]


@njit(**STEP_JIT_OPTIONS)
def _unload_lane(lanes, l, work):
    """The accepted step of lane l into the case's scratch rows: the fifth-order solution
    (W_Y_NEW), the dense output (W_Q) and the last stage (W_K_LAST, FSAL)."""
    for i in range(N_STATE):
        work[W_Y_NEW, i] = lanes[(LN_Y_NEW + i) * LANES + l]
        work[W_K_LAST, i] = lanes[(LN_K + 6 * N_STATE + i) * LANES + l]
        for j in range(4):
            work[W_Q + j, i] = lanes[(LN_Q + N_STATE * j + i) * LANES + l]


@njit(**STEP_JIT_OPTIONS)
def _record_lane_step(lanes, l, c, batch, cases):
    """The history inside the ordinary step that lane l just took (case c of the
    :class:`Batch`, with the lane's run and scratch in :class:`LaneCases`), from the
    lane's previous-step rows (the scratch rows of the previous step, W_Y_PREV and
    W_Q_PREV, serve as their copy until the lane hands its run back).

    Takes the batch's arrays whole and slices them here, without reference counting:
    views made at every step in the caller, which counts references, cost as much as
    the step itself."""
    g = c if batch.grids.shape[0] > 1 else 0
    run = cases.runs[l]
    work = cases.works[l]
    y = work[W_Y_PREV]
    q = work[W_Q_PREV:W_Q_PREV + 4]
    for i in range(N_STATE):
        y[i] = lanes[(LN_Y_PREV + i) * LANES + l]
        for j in range(4):
            q[j, i] = lanes[(LN_Q_PREV + N_STATE * j + i) * LANES + l]
    step = Dense(lanes[LN_T_PREV * LANES + l], lanes[LN_H_PREV * LANES + l], y, q)
    i_grid, n_eval = _record_history(batch.grids[g], run.i_grid, step, lanes[LN_T * LANES + l],
                                     Model(batch.params[c], run.mu_t, run.inv_fr2),
                                     batch.hists[g], work, run.stage)
    run.i_grid = i_grid
    lanes[LN_N_RHS * LANES + l] += n_eval


@njit(**STEP_JIT_OPTIONS)
def lane_keep_steps(lanes, case_of, works, steps):
    """Keep the ordinary step that lane_advance just took in every lane of a batch that
    records bands (:func:`_keep_step`, into steps[l], lane l's buffer), from the lane's
    previous-step rows (the scratch rows of the previous step, W_Y_PREV and W_Q_PREV,
    serve as their copy until the lane hands its run back). One call per round of steps:
    a call per lane and step, with its arguments, would cost as much as the force
    samples."""
    for l in range(LANES):
        if case_of[l] < 0 or lanes[LN_OK * LANES + l] != LANE_ORDINARY:
            continue
        work = works[l]
        forces = work[W_FORCES]
        y = work[W_Y_PREV]
        q = work[W_Q_PREV:W_Q_PREV + 4]
        _lane_force_samples(lanes, l, forces)
        if not _samples_finite(forces):
            for i in range(N_STATE):
                y[i] = lanes[(LN_Y_PREV + i) * LANES + l]
                for j in range(4):
                    q[j, i] = lanes[(LN_Q_PREV + N_STATE * j + i) * LANES + l]
        step = Dense(lanes[LN_T_PREV * LANES + l], lanes[LN_H_PREV * LANES + l], y, q)
        _keep_step(work[BAND_CURSOR], steps[l], step, lanes[LN_T * LANES + l],
                   lanes[LN_HELD * LANES + l] == 1.0, forces)


# ---------------------------------------------------------------------------------------
# Bands: a case's force on the band grids from its kept steps, and the histograms
# ---------------------------------------------------------------------------------------
@njit(inline="always", **STEP_JIT_OPTIONS)
def _band_forces(axis, scale, lo, hi, step, model, held, values):
    """values[j] = f_x at t* = axis[j] * scale on the dense output of the step
    (:class:`Dense`) for lo <= j < hi: the bits of :func:`model_rhs` at
    :func:`_dense_eval`'s state, in loops without calls or branches, which compile to
    vector instructions."""
    points = axis[lo:hi]
    out = values[lo:hi]
    p = model.p
    t, h, y, q = step
    if held:
        r = y[Y_R]  # the held radius
        _, inv_mass = held_constants(p[P_K_C], p[P_B_X], model.mu_t, r)
        cd_r2 = p[P_C_D] * (r * r)
        bx_r3 = p[P_B_X] * (r * r * r)
        for j in range(points.shape[0]):
            theta = (points[j] * scale - t) / h
            force, _, _ = held_terms(_dense_component(y, q, Y_UF, theta),
                                     _dense_component(y, q, Y_GAMMA, theta), cd_r2,
                                     bx_r3, inv_mass, model.inv_fr2)
            out[j] = force * (8.0 / 3.0)
    else:
        coefficients = case_coefficients(p, model.mu_t, model.inv_fr2)
        for j in range(points.shape[0]):
            theta = (points[j] * scale - t) / h
            force, _, _, _, _, ok = opening_terms(
                _dense_component(y, q, Y_UF, theta), _dense_component(y, q, Y_R, theta),
                _dense_component(y, q, Y_W, theta), _dense_component(y, q, Y_GAMMA, theta),
                coefficients)
            out[j] = force * (8.0 / 3.0) if ok else np.nan


@njit(inline="always", **STEP_JIT_OPTIONS)
def _record_force(axis, scale, i_grid, step, t_end, model, held, values):
    """f_x at the band grid points axis[i] * scale (t*) from i_grid (no point below zero:
    :func:`_first_point`) up to t_end, on the dense output of the step (:class:`Dense`,
    phase ``held``), into values[i]. Returns the next grid index."""
    n = axis.shape[0]
    end = i_grid
    while end < n and axis[end] * scale <= t_end:
        end += 1
    if end > i_grid:
        _band_forces(axis, scale, i_grid, end, step, model, held, values)
    return end


@njit(inline="always", **STEP_JIT_OPTIONS)
def _interpolate_forces(axis, scale, i_grid, span, quartic, values):
    """As :func:`_record_force` over the step's ``span`` (t, 1 / h, t_end), from the
    ``quartic`` (f0, a1, a2, a3, a4): f0 + theta (a1 + theta (a2 + theta (a3 + theta
    a4))) of the step's force samples (QUARTIC), from i_grid on (no point below zero:
    :func:`_first_point`). The points are found first, then evaluated in a loop without
    branches, which compiles to vector instructions."""
    t, inv_h, t_end = span
    f0, a1, a2, a3, a4 = quartic
    n = axis.shape[0]
    end = i_grid
    while end < n and axis[end] * scale <= t_end:
        end += 1
    for i in range(i_grid, end):
        theta = (axis[i] * scale - t) * inv_h
        values[i] = f0 + theta * (a1 + theta * (a2 + theta * (a3 + theta * a4)))
    return end


@njit(inline="always", **STEP_JIT_OPTIONS)
def _first_point(axis, scale):
    """The first band grid point at or after t* = 0 (axis[i] * scale), or past a
    grid without one."""
    i = 0
    while i < axis.shape[0] and axis[i] * scale < 0.0:
        i += 1
    return i


@njit(inline="always", **JIT_OPTIONS)
def _samples_finite(forces):
    """Whether a step's band values come from its force samples (all finite)."""
    return (math.isfinite(forces[0]) and math.isfinite(forces[1]) and math.isfinite(forces[2])
            and math.isfinite(forces[3]) and math.isfinite(forces[4]))


@njit(inline="always", **STEP_JIT_OPTIONS)
def _keep_step(cursor, steps, step, t_end, held, forces):
    """Keep the accepted step (:class:`Dense`) cut at t_end (phase ``held``) as the next
    row of ``steps`` for the case's band values: its times and the quartic through its
    force samples, or, where they are not all finite, 1 / h NaN and its starting state and
    dense output. A full buffer
    sets the cursor's count to STEPS_OVERFLOW (the caller integrates again with more
    room)."""
    n = int(cursor[C_KEPT])
    if n < 0:
        return
    if n == steps.shape[0]:
        cursor[C_KEPT] = STEPS_OVERFLOW
        return
    kept = steps[n]
    kept[STEP_TIMES, KS_T] = step.t
    kept[STEP_TIMES, KS_H] = step.h
    kept[STEP_TIMES, KS_T_END] = t_end
    kept[STEP_TIMES, KS_PHASE] = PHASE_HELD if held else PHASE_OPENING
    if _samples_finite(forces):
        kept[STEP_TIMES, KS_INV_H] = 1.0 / step.h
        quartic = kept[STEP_QUARTIC]
        quartic[0], quartic[1], quartic[2], quartic[3], quartic[4] = _step_quartic(forces)
    else:
        kept[STEP_TIMES, KS_INV_H] = np.nan
        for i in range(N_STATE):
            kept[STEP_Y, i] = step.y[i]
            for j in range(4):
                kept[STEP_Q + j, i] = step.q[j, i]
    cursor[C_KEPT] = n + 1


@njit(inline="always", **STEP_JIT_OPTIONS)
def _step_quartic(forces):
    """(f0, a1, a2, a3, a4) of the quartic through a kept step's force samples (QUARTIC)."""
    f0, f1, f2, f3, f4 = forces[0], forces[1], forces[2], forces[3], forces[4]
    return (f0,
            Q10 * f0 + Q11 * f1 + Q12 * f2 + Q13 * f3 + Q14 * f4,
            Q20 * f0 + Q21 * f1 + Q22 * f2 + Q23 * f3 + Q24 * f4,
            Q30 * f0 + Q31 * f1 + Q32 * f2 + Q33 * f3 + Q34 * f4,
            Q40 * f0 + Q41 * f1 + Q42 * f2 + Q43 * f3 + Q44 * f4)


@njit(inline="always", **STEP_JIT_OPTIONS)
def _replay_grid(steps, n_kept, model, axis, scale, values):
    """f_x at the band grid points t* = axis[i] * scale (from the first at or after t* = 0)
    into values[i], each from the first kept step that ends at or after it: on the step's
    quartic, (f0 + theta (a1 + theta (a2 + theta (a3 + theta a4)))), theta = (t* - t) / h,
    or from the model on its dense output where it has none (:func:`_record_force`).
    Points past the last step are left as they are. One walk over points and steps
    together: a step holds about two points of a grid."""
    n = axis.shape[0]
    i = _first_point(axis, scale)
    s = 0
    while i < n and s < n_kept:
        x = axis[i] * scale
        times = steps[s, STEP_TIMES]
        if x > times[KS_T_END]:
            s += 1
            continue
        inv_h = times[KS_INV_H]
        if inv_h == inv_h:
            quartic = steps[s, STEP_QUARTIC]
            theta = (x - times[KS_T]) * inv_h
            values[i] = quartic[0] + theta * (quartic[1] + theta * (quartic[2] + theta * (
                quartic[3] + theta * quartic[4])))
            i += 1
        else:
            step = Dense(times[KS_T], times[KS_H], steps[s, STEP_Y], steps[s, STEP_Q:STEP_Q + 4])
            i = _record_force(axis, scale, i, step, times[KS_T_END], model,
                              times[KS_PHASE] == PHASE_HELD, values)
            s += 1


@njit(**STEP_JIT_OPTIONS)
def _replay_bands(steps, n_kept, model, t_inflation, band_grids, scales, values):
    """The band values of an ended case from its kept steps, grid by grid
    (:func:`_replay_grid`), into values[G_*] (one buffer per grid of ``band_grids``): on
    t*, on the time grid times scales[CS_TIME_TO_T_STAR] and times
    scales[CS_TIME_TO_T_STAR_FACTORED], and (for a case that inflated) on t / t_i*."""
    _replay_grid(steps, n_kept, model, band_grids[G_T_STAR], 1.0, values[G_T_STAR])
    _replay_grid(steps, n_kept, model, band_grids[G_TIME], scales[CS_TIME_TO_T_STAR],
                 values[G_TIME])
    _replay_grid(steps, n_kept, model, band_grids[G_TIME_FACTORED],
                 scales[CS_TIME_TO_T_STAR_FACTORED], values[G_TIME_FACTORED])
    if math.isfinite(t_inflation):
        _replay_grid(steps, n_kept, model, band_grids[G_T_NORMALIZED], t_inflation,
                     values[G_T_NORMALIZED])


@njit(**STEP_JIT_OPTIONS)
def _replay_stage_bands(steps, n_kept, model, out, grid, values):
    """The per-stage t / t_i band values of an ended reefed case (:class:`CaseIO`'s
    ``out``) from its kept steps, as :func:`_replay_bands` does the whole case's.

    ``values`` holds one segment of len(grid) per t / t_i axis (G_T_NORMALIZED): the whole
    case's (:func:`_replay_bands`), then reefed stage 1, 2, ... and the full stage last.
    Segment k holds the force at t* = t_start + grid[i] t_i of its stage, t_i its own
    inflation time (reefed stage: R_T_REACHED - R_T_START; full stage: O_T_INFLATION -
    O_FULL_T_START), up to the stage's release (R_T_DISREEF; the full stage: the case's
    end), NaN after it. A stage with no inflation time of its own (skipped, released
    before reached, tight, or never entered) keeps NaN throughout. With one segment (no
    stage axes) there is nothing to do."""
    n_grid = grid.shape[0]
    n_segments = values.shape[0] // n_grid if n_grid > 0 else 0
    for segment in range(1, n_segments):
        if segment == n_segments - 1:
            start, reached, end = out[O_FULL_T_START], out[O_T_INFLATION], math.inf
        else:
            slot = _reefed_slot(segment)
            start, reached = out[slot + R_T_START], out[slot + R_T_REACHED]
            end = out[slot + R_T_DISREEF]
            if math.isnan(end):  # the case ended in the stage
                end = math.inf
        t_i = reached - start
        if not t_i > 0.0:
            continue
        block = values[segment * n_grid:(segment + 1) * n_grid]
        stage_end = end - start
        i = 0
        # Each kept step shifted to the stage's start: the grid's t* is grid[i] t_i there.
        for s in range(n_kept):
            kept = steps[s]
            t = kept[STEP_TIMES, KS_T] - start
            if t >= stage_end:
                break
            t_end = min(kept[STEP_TIMES, KS_T_END] - start, stage_end)
            if t_end <= 0.0:  # before the stage; at its start, its own first step holds u = 0
                continue
            inv_h = kept[STEP_TIMES, KS_INV_H]
            if inv_h == inv_h:
                a = kept[STEP_QUARTIC]
                i = _interpolate_forces(grid, t_i, i, (t, inv_h, t_end),
                                        (a[0], a[1], a[2], a[3], a[4]), block)
            else:
                held = kept[STEP_TIMES, KS_PHASE] == PHASE_HELD
                step = Dense(t, kept[STEP_TIMES, KS_H], kept[STEP_Y], kept[STEP_Q:STEP_Q + 4])
                i = _record_force(grid, t_i, i, step, t_end, model, held, block)
            if i == n_grid:
                break


@njit(**STEP_JIT_OPTIONS)
def _histogram_slot(x, edges, bins_per_unit):
    """Slot of x in a band histogram row over ``edges`` (n_edges + 2 slots: underflow,
    bin 0 .. bin n_edges - 2, overflow, NaN), the rule of pipeline.stats.QuantileBands:
    ``searchsorted(edges, x, side="right")`` (x < edges[0] to 0, edges[i] <= x <
    edges[i + 1] to i + 1, x > edges[-1] and inf to n_edges), with edges[-1] itself in
    the last bin and NaN in the last slot. The guess from uniform spacing
    (``bins_per_unit``: bins over the edges' span) is corrected against the edges, so
    the slot is exact for any ascending edges."""
    n_edges = edges.shape[0]
    if math.isnan(x):
        return n_edges + 1
    if x == edges[n_edges - 1]:
        return n_edges - 1
    guess = (x - edges[0]) * bins_per_unit + 1.0
    if guess <= 0.0:
        slot = 0
    elif guess >= n_edges:
        slot = n_edges
    else:
        slot = int(guess)
    while slot > 0 and x < edges[slot - 1]:
        slot -= 1
    while slot < n_edges and x >= edges[slot]:
        slot += 1
    return slot


@njit(**STEP_JIT_OPTIONS)
def _count_row(values, scale, edges, counts):
    """counts[g, slot of values[g] * scale] += 1 for every grid point g (one case)."""
    bins_per_unit = (edges.shape[0] - 1) / (edges[edges.shape[0] - 1] - edges[0])
    for g in range(values.shape[0]):
        counts[g, _histogram_slot(values[g] * scale, edges, bins_per_unit)] += 1


@njit(inline="always", **STEP_JIT_OPTIONS)
def _log_or_low(x):
    """ln x for x > 0; -inf for x <= 0 (the underflow of a log band); NaN for NaN."""
    if x > 0.0:
        return math.log(x)
    if x <= 0.0:
        return -math.inf
    return x


@njit(**STEP_JIT_OPTIONS)
def _count_log_row(values, scale, edges, counts):
    """counts[g, slot of ln(values[g] * scale)] += 1 for every grid point g (one case): a
    value at or below zero in the underflow, NaN in the NaN slot."""
    bins_per_unit = (edges.shape[0] - 1) / (edges[edges.shape[0] - 1] - edges[0])
    for g in range(values.shape[0]):
        counts[g, _histogram_slot(_log_or_low(values[g] * scale), edges, bins_per_unit)] += 1


@njit(**JIT_OPTIONS)
def histogram_counts(values, edges, counts):
    """Add every row of ``values`` (n_cases, n_grid) to the band histograms ``counts``
    (int64[n_grid, n_edges + 2]; the slots of :func:`_histogram_slot`)."""
    for i in range(values.shape[0]):
        _count_row(values[i], 1.0, edges, counts)


@njit(**JIT_OPTIONS)
def log_histogram_counts(values, edges, counts):
    """:func:`histogram_counts` of ln(values) (a value at or below zero in the underflow)."""
    for i in range(values.shape[0]):
        _count_log_row(values[i], 1.0, edges, counts)


@njit(**STEP_JIT_OPTIONS)
def _slot_row(values, scale, edges, slots, at):
    """slots[at + g] = the slot of values[g] * scale over ``edges`` for every grid point g
    (:func:`_count_row`'s); returns at + len(values)."""
    bins_per_unit = (edges.shape[0] - 1) / (edges[edges.shape[0] - 1] - edges[0])
    for g in range(values.shape[0]):
        slots[at + g] = _histogram_slot(values[g] * scale, edges, bins_per_unit)
    return at + values.shape[0]


@njit(**STEP_JIT_OPTIONS)
def _log_slot_row(values, scale, edges, slots, at):
    """As :func:`_slot_row` for ln(values[g] * scale) (:func:`_count_log_row`'s slot)."""
    bins_per_unit = (edges.shape[0] - 1) / (edges[edges.shape[0] - 1] - edges[0])
    for g in range(values.shape[0]):
        slots[at + g] = _histogram_slot(_log_or_low(values[g] * scale), edges, bins_per_unit)
    return at + values.shape[0]


@njit(**STEP_JIT_OPTIONS)
def _pend_case(values, scales, counting):
    """A case's band values (one buffer per band grid, G_*) as their slots in the next row
    of counting.pending (:class:`BandCounts`), in the histograms' order (B_*), with the
    case's ``scales`` (CS_*): the model's f_x and force, and, where there are factored
    bands, ln of the force times the case's force factor (see
    :func:`integrate_batch_bands`); counted when the rows are full."""
    edges = counting.edges
    row = counting.pending[counting.n_pending[0]]
    force = scales[CS_FORCE]
    at = _slot_row(values[G_T_STAR], 1.0, edges[E_FX], row, 0)
    at = _slot_row(values[G_TIME], force, edges[E_FORCE], row, at)
    at = _slot_row(values[G_T_NORMALIZED], 1.0, edges[E_FX], row, at)
    at = _slot_row(values[G_T_NORMALIZED], force, edges[E_FORCE], row, at)
    if edges[E_LOG_FORCE_FACTORED].shape[0] >= 2:
        factored = scales[CS_FORCE_FACTORED]
        at = _log_slot_row(values[G_TIME_FACTORED], factored, edges[E_LOG_FORCE_FACTORED], row, at)
        _log_slot_row(values[G_T_NORMALIZED], factored, edges[E_LOG_FORCE_FACTORED], row, at)
    counting.n_pending[0] += 1
    if counting.n_pending[0] == counting.pending.shape[0]:
        _count_pending(counting)


@njit(**STEP_JIT_OPTIONS)
def _count_pending(counting):
    """Count the pending cases' slots (:func:`_pend_case`) into counting.counts, a
    histogram row at a time, and empty the pending rows."""
    pending, n = counting.pending, counting.n_pending[0]
    at = 0
    for b in range(N_BANDS):
        histogram = counting.counts[b]
        for g in range(histogram.shape[0]):
            row = histogram[g]
            column = at + g
            for k in range(n):
                row[pending[k, column]] += 1
        at += histogram.shape[0]
    counting.n_pending[0] = 0


@njit(inline="always", **STEP_JIT_OPTIONS)
def _lane_values(values, l):
    """Lane l's band values buffers (rows l of the batch's, one per band grid)."""
    return (values[G_T_STAR][l], values[G_TIME][l], values[G_TIME_FACTORED][l],
            values[G_T_NORMALIZED][l])


# ---------------------------------------------------------------------------------------
# Phase switches (see Phases above)
# ---------------------------------------------------------------------------------------
@njit(inline="always", **STEP_JIT_OPTIONS)
def _reefed_slot(stage):
    """The first out slot of reefed stage ``stage``'s results (add R_*)."""
    return O_REEFED + (stage - 1) * N_REEFED_OUT


@njit(**STEP_JIT_OPTIONS)
def _fold_phase_peak(run, out):
    """At the end of a phase: its peak (best_t, best_f) into its stage's peak in ``out``
    and into the peak of the phases so far (open_t, open_f, open_stage; NaN: none yet).
    Ties keep the earlier."""
    stage = run.stage
    slot = O_FULL_FX_PEAK if stage == 0 else _reefed_slot(stage) + R_FX_PEAK
    slot_t = O_FULL_T_FX_PEAK if stage == 0 else _reefed_slot(stage) + R_T_FX_PEAK
    if math.isnan(out[slot]) or run.best_f > out[slot]:
        out[slot] = run.best_f
        out[slot_t] = run.best_t
    if math.isnan(run.open_f) or run.best_f > run.open_f:
        run.open_t, run.open_f, run.open_stage = run.best_t, run.best_f, stage


@njit(**STEP_JIT_OPTIONS)
def _restart(p, run, work, phase):
    """A new phase from the state work[W_Y] at run.t: the phase into the run record and
    the scratch rows, a new first stage, initial step and peak search. Returns (f_x,
    whether the geometry exists) at the start."""
    t = run.t
    run.phase = phase
    work[:, Y_PHASE] = phase
    y = work[W_Y]
    model = Model(p, run.mu_t, run.inv_fr2)
    fx, ok = model_rhs(y, model, work[W_K_FIRST])
    run.h = _initial_step(y, work[W_K_FIRST], model, work)
    run.n_rhs += 2.0
    run.best_t, run.best_f = t, fx
    run.t1, run.f1 = t, fx
    run.t0, run.f0 = t, -np.inf
    run.t_prev, run.h_prev = t, 0.0
    return fx, ok


@njit(**STEP_JIT_OPTIONS)
def _start_held_phase(case, run, work):
    """Full inflation in the continued mode: restart on the held canopy from the
    projected state (r_c = r_target = 1, dr_c/dt* = 0, dx_f/dt* kept), with a new first
    stage, a new initial step and a new peak search, for post_inflation times the full
    stage's own inflation time: to t* = (1 + post_inflation) t_i* - post_inflation
    full_t_start (t_i* - full_t_start the time from the last release, 0 unreefed, to
    r_c = 1), or t_max."""
    p = case.p
    run.opening_status = run.status
    _fold_phase_peak(run, case.out)
    y = work[W_Y]
    y[Y_R] = run.r_target
    y[Y_W] = 0.0
    fx, _ = _restart(p, run, work, PHASE_HELD)
    t = run.t
    post = p[P_POST_INFLATION]
    t_end_held = (1.0 + post) * t - post * case.out[O_FULL_T_START]
    run.t_stop = min(p[P_T_MAX], t_end_held)
    run.stop_status = (ST_END_REACHED if t_end_held <= p[P_T_MAX]
                       else ST_NOT_INFLATED_BY_T_MAX)
    run.status = ST_SLACK_LINES if fx < 0.0 else ST_RUNNING


@njit(**STEP_JIT_OPTIONS)
def _track_line_force(p, run, out, t, u, fx):
    """The reefing line's radial force (:func:`line_radial_force`) of the canopy held at
    the stage's radius run.r_target at time t (dx_f/dt* u, line force fx) into the
    stage's highest (out, R_LINE_PEAK and R_T_LINE_PEAK)."""
    slot = _reefed_slot(run.stage)
    f_r = line_radial_force(run.r_target, u, fx, p[P_C_R], p[P_X0])
    if math.isnan(out[slot + R_LINE_PEAK]) or f_r > out[slot + R_LINE_PEAK]:
        out[slot + R_LINE_PEAK] = f_r
        out[slot + R_T_LINE_PEAK] = t


@njit(**STEP_JIT_OPTIONS)
def _start_reefed_hold(case, run, work):
    """r_c reached the reefed stage's radius r_r (run.r_target): the line stops the
    canopy there (docs/reefing.md s. 3). The state is projected to r_c = r_r,
    dr_c/dt* = 0 with x_f, dx_f/dt* and gamma kept (the radial momentum goes into the
    inelastic line as an impulse, which no force history shows, as at r_c = 1 in the
    continued mode), and the integrator restarts on the held canopy's equations at r_r
    (PHASE_REEFED) until the stage's release (t_stop, unchanged), or an earlier end."""
    out = case.out
    out[_reefed_slot(run.stage) + R_T_REACHED] = run.t
    _fold_phase_peak(run, out)
    y = work[W_Y]
    y[Y_R] = run.r_target
    y[Y_W] = 0.0
    fx, _ = _restart(case.p, run, work, PHASE_REEFED)
    run.status = ST_SLACK_LINES if fx < 0.0 else ST_RUNNING
    _track_line_force(case.p, run, out, run.t, y[Y_UF], fx)


@njit(**STEP_JIT_OPTIONS)
def _enter_stage(case, run, stage, t):
    """The case enters reefed stage ``stage`` (1..) at t*: its start, and the phase's
    limits in the run record (r_target its radius r_r, t_stop its release or t_max). A
    stage whose release is not after t is skipped (its status, its release at t) and the
    next one entered; after the last stage given, the full stage (r_target 1, its start
    full_t_start)."""
    p, out = case.p, case.out
    while stage <= REEFED_STAGES and not math.isnan(p[P_REEF_RADIUS + stage - 1]):
        slot = _reefed_slot(stage)
        out[slot + R_T_START] = t
        release = p[P_DISREEF + stage - 1]
        if release > t:
            run.stage = stage
            run.r_target = p[P_REEF_RADIUS + stage - 1]
            run.t_stop = min(p[P_T_MAX], release)
            run.stop_status = ST_DISREEF if release <= p[P_T_MAX] else ST_NOT_INFLATED_BY_T_MAX
            return
        out[slot + R_STATUS] = REEF_SKIPPED
        out[slot + R_T_DISREEF] = t
        stage += 1
    run.stage = 0
    run.r_target = 1.0
    run.t_stop = p[P_T_MAX]
    run.stop_status = ST_NOT_INFLATED_BY_T_MAX
    out[O_FULL_T_START] = t


@njit(**STEP_JIT_OPTIONS)
def _release_stage(case, run, work):
    """The reefed stage's release time (t_stop, ST_DISREEF): the line is cut (docs/
    reefing.md s. 4). Held, the canopy goes on from r_c = r_r with dr_c/dt* = 0; not yet
    at r_r, from where it is (released before reached). The integrator restarts on the
    opening's equations towards the next stage's radius (skipping those whose release
    is not after this one), or towards r_c = 1. The time is set to the release itself
    (the step that ends there lands within 1e-12 of it, :func:`_step_ready`)."""
    out = case.out
    run.t = run.t_stop
    slot = _reefed_slot(run.stage)
    y = work[W_Y]
    out[slot + R_STATUS] = (REEF_REACHED if run.phase == PHASE_REEFED
                            else REEF_RELEASED_BEFORE_REACHED)
    out[slot + R_T_DISREEF] = run.t
    out[slot + R_VELOCITY_AT_DISREEF] = y[Y_UF]
    _fold_phase_peak(run, out)
    _enter_stage(case, run, run.stage + 1, run.t)
    fx, ok = _restart(case.p, run, work, PHASE_OPENING)
    finite = True
    for i in range(N_STATE):
        finite &= math.isfinite(work[W_K_FIRST, i])
    run.status = ST_RUNNING
    if not ok:
        run.status = ST_GEOMETRY_IMPOSSIBLE
    elif not finite:
        run.status = ST_NON_FINITE
    elif fx < 0.0:
        run.status = ST_SLACK_LINES


@njit(**STEP_JIT_OPTIONS)
def _case_ready(case, run, work):
    """Whether the case (:class:`CaseIO`) takes another step (:func:`_step_ready`),
    releasing its reefed stages whose release time it has reached on the way."""
    while not _step_ready(case.p, run):
        if run.status != ST_DISREEF:
            return False
        _release_stage(case, run, work)
    return True


@njit(**STEP_JIT_OPTIONS)
def _end_phase(case, run, work):
    """What follows the step that ended a phase with run.status (not ST_RUNNING): r_c at
    a reefed stage's radius (ST_INFLATED with r_target < 1), the hold there
    (:func:`_start_reefed_hold`); at full inflation (ST_INFLATED), the results there and,
    in the continued mode, the held phase (:func:`_start_held_phase`); any other end ends
    the case. With :func:`_case_ready` (the releases) the one place that chains the
    phases: a new phase starts here, after the event that ends the one before."""
    if run.status != ST_INFLATED:
        return
    if run.r_target < 1.0:
        _start_reefed_hold(case, run, work)
        return
    out = case.out
    y = work[W_Y]
    out[O_T_INFLATION] = run.t
    out[O_FX_AT_INFLATION] = run.f1
    out[O_X_AT_INFLATION] = y[Y_XF]
    out[O_VELOCITY_AT_INFLATION] = y[Y_UF]
    if run.stage > 0:
        # A reefed stage of radius 1 is the full opening itself: reached at r_c = 1, never
        # released; the full stage starts at its start and carries its peak.
        slot = _reefed_slot(run.stage)
        _fold_phase_peak(run, out)
        out[slot + R_STATUS] = REEF_REACHED
        out[slot + R_T_REACHED] = run.t
        out[O_FULL_T_START] = out[slot + R_T_START]
        out[O_FULL_FX_PEAK] = out[slot + R_FX_PEAK]
        out[O_FULL_T_FX_PEAK] = out[slot + R_T_FX_PEAK]
        run.open_stage = 0
        run.stage = 0
    if case.p[P_MODE] == MODE_CONTINUED:
        _start_held_phase(case, run, work)


# ---------------------------------------------------------------------------------------
# Drivers: a case from start to end, one case, a block of cases in lanes, batches
# ---------------------------------------------------------------------------------------
@njit(**STEP_JIT_OPTIONS)
def _case_start(case, run, work, values):
    """Set up a case (:class:`CaseIO`): NaN results, history and band values, the initial
    state, its first stage and step size, the run record in its opening phase. Returns
    (status, done): done True if the case ended before its first step with nothing more
    to record (invalid inputs, no geometry at the start)."""
    p, grid, hist, out = case
    for i in range(N_OUT):
        out[i] = np.nan
    for i in range(hist.shape[0]):
        for j in range(N_HIST):
            hist[i, j] = np.nan
    values[G_T_STAR][:] = np.nan
    values[G_TIME][:] = np.nan
    values[G_TIME_FACTORED][:] = np.nan
    values[G_T_NORMALIZED][:] = np.nan
    work[BAND_CURSOR, :] = 0.0
    out[O_N_STEPS] = 0.0
    out[O_N_REJECTED] = 0.0
    out[O_N_RHS] = 0.0
    for stage in range(1, REEFED_STAGES + 1):
        given = not math.isnan(p[P_REEF_RADIUS + stage - 1])
        out[_reefed_slot(stage) + R_STATUS] = REEF_NOT_REACHED if given else REEF_NONE
    status = _validate(p)
    if status != ST_RUNNING:
        return status, True

    kt = p[P_K_T]
    mu_t = 0.0 if math.isinf(kt) else 1.0 / kt
    fr = p[P_FROUDE]
    inv_fr2 = 0.0 if math.isinf(fr) else 1.0 / (fr * fr)
    model = Model(p, mu_t, inv_fr2)
    k0 = work[W_K_FIRST]
    y = work[W_Y]
    work[W_Q_PREV:W_Q_PREV + 4, :] = 0.0
    work[W_Y_PREV, :] = 0.0
    work[:, Y_PHASE] = PHASE_OPENING
    y[Y_XF] = 0.0
    y[Y_UF] = p[P_DXDT0]
    y[Y_R] = p[P_R0]
    y[Y_W] = p[P_DRDT0]
    y[Y_GAMMA] = p[P_GAMMA0]
    # The first stage: the phase's limits (its radius, its release), skipping the stages
    # released at t* = 0.
    _enter_stage(case, run, 1, 0.0)
    run.phase = PHASE_OPENING
    if run.r_target < 1.0 and run.r_target <= p[P_R0]:
        # A tight stage (docs/reefing.md s. 2): the line stops the canopy in the filling
        # phase that the model does not describe; held from the start at r_r, r0 taken as
        # the reefed bag-strip radius.
        run.phase = PHASE_REEFED
        work[:, Y_PHASE] = PHASE_REEFED
        y[Y_R] = run.r_target
        y[Y_W] = 0.0
        out[_reefed_slot(run.stage) + R_T_REACHED] = 0.0
    fx, ok = model_rhs(y, model, k0)
    if not ok:
        return ST_GEOMETRY_IMPOSSIBLE, True
    start_finite = True
    for i in range(N_STATE):
        start_finite &= math.isfinite(k0[i])
    i_grid = 0
    while i_grid < grid.shape[0] and grid[i_grid] < 0.0:
        i_grid += 1
    status = ST_RUNNING if start_finite else ST_NON_FINITE
    if status == ST_RUNNING and fx < 0.0:
        status = ST_SLACK_LINES

    run.t = 0.0
    run.h = _initial_step(y, k0, model, work)
    # Samples of f_x, every half step: (t1, f1) the latest, (t0, f0) the one before.
    run.t0, run.f0 = 0.0, -np.inf
    run.t1, run.f1 = 0.0, fx
    run.best_t, run.best_f = 0.0, fx
    run.t_prev, run.h_prev = 0.0, 0.0
    # The peak of the phases before the current one, kept when a phase starts its own
    # search.
    run.open_t, run.open_f, run.open_stage = np.nan, np.nan, 0
    run.status = status
    run.last_failure = ST_STEP_SIZE_UNDERFLOW
    run.opening_status = ST_RUNNING
    run.n_steps = 0.0
    run.n_rejected = 0.0
    run.n_rhs = 2.0  # the first stage and the initial step's trial
    run.i_grid = i_grid
    run.mu_t = mu_t
    run.inv_fr2 = inv_fr2
    if run.phase == PHASE_REEFED:
        _track_line_force(p, run, out, 0.0, y[Y_UF], fx)
    return status, False


@njit(**STEP_JIT_OPTIONS)
def _step_finish(lanes, l, case, run, work, steps, bands):
    """The step that lane l computed for the case (:class:`CaseIO`): rejected (a smaller
    step), or accepted and cut at a terminal event inside it, its history and peak search
    recorded, the step kept in ``steps`` for the band values (with ``bands``), the state
    advanced, and the next step size chosen (or the phase ended, :func:`_end_phase`)."""
    run.n_rhs += 6.0
    if _reject_step(run, lanes, l):
        return
    # Accepted step [t, t + h], cut at a terminal event inside it.
    p = case.p
    model = Model(p, run.mu_t, run.inv_fr2)
    t = run.t
    h = run.h
    held = run.phase != PHASE_OPENING
    err = lanes[LN_ERR * LANES + l]
    q = work[W_Q:W_Q + 4]
    y = work[W_Y]
    y_new = work[W_Y_NEW]
    d_tmp = work[W_D_TMP]
    step = Dense(t, h, y, q)
    _unload_lane(lanes, l, work)
    run.n_steps += 1.0
    run.last_failure = ST_STEP_SIZE_UNDERFLOW
    fx_new = lanes[LN_FX_NEW * LANES + l]
    n_rhs = 0
    theta_end, status = _terminal_event(y, y_new, q, p, run.r_target, work[W_Y_TMP])
    if status != ST_RUNNING:
        _dense_eval(y, q, theta_end, y_new)
        fx_new, ok = model_rhs(y_new, model, d_tmp)
        n_rhs += 1
        if not ok:
            fx_new = -np.inf
    if fx_new < 0.0 and math.isfinite(fx_new):
        # The lines went slack before the step's end (or its event).
        theta_end, n_eval = _locate_slack(y, q, theta_end, run.f1, fx_new, model, work)
        status = ST_SLACK_LINES
        _dense_eval(y, q, theta_end, y_new)
        fx_new, _ = model_rhs(y_new, model, d_tmp)
        n_rhs += n_eval + 1
    t_end = t + theta_end * h

    i_grid, n_eval = _record_history(case.grid, run.i_grid, step, t_end, model, case.hist, work,
                                     run.stage)
    run.i_grid = i_grid
    n_rhs += n_eval
    fx_mid = lanes[LN_FX_MID * LANES + l] if theta_end == 1.0 else np.nan
    forces = work[W_FORCES]
    if bands:
        _lane_force_samples(lanes, l, forces)
        if theta_end != 1.0 or status != ST_RUNNING:
            forces[0] = np.nan  # an event or slack lines in the step: the model point by point
    prev = Dense(run.t_prev, run.h_prev, work[W_Y_PREV], work[W_Q_PREV:W_Q_PREV + 4])
    n_rhs += _track_peak(run, theta_end, fx_new, fx_mid, step, prev, model, work)
    if bands:
        _keep_step(work[BAND_CURSOR], steps, step, t_end, held, forces)
    run.n_rhs += n_rhs
    if run.phase == PHASE_REEFED:
        _track_line_force(p, run, case.out, t_end, y_new[Y_UF], fx_new)

    # Advance.
    for i in range(N_STATE):
        work[W_Y_PREV, i] = y[i]
        for j in range(4):
            work[W_Q_PREV + j, i] = q[j, i]
        y[i] = y_new[i]
        work[W_K_FIRST, i] = work[W_K_LAST, i]
    run.t_prev, run.h_prev = t, h
    run.t = t_end
    run.status = status
    if status != ST_RUNNING:
        _end_phase(case, run, work)
        return
    factor = FACTOR_MAX if err == 0.0 else min(FACTOR_MAX, _step_factor(err))
    run.h = h * factor


@njit(**STEP_JIT_OPTIONS)
def _case_end(p, run, work, out):
    """The results of a case whose integration has ended; returns its status (the
    opening's in the continued mode, or ST_HELD_PHASE_FAILED where the held phase
    failed numerically)."""
    y = work[W_Y]
    status = run.status
    out[O_N_STEPS] = run.n_steps
    out[O_N_REJECTED] = run.n_rejected
    out[O_N_RHS] = run.n_rhs
    out[O_T_END] = run.t
    out[O_X_END] = y[Y_XF]
    out[O_VELOCITY_END] = y[Y_UF]
    out[O_R_END] = y[Y_R]
    out[O_GAMMA_END] = y[Y_GAMMA]
    out[O_FX_END] = run.f1
    best_t, best_f = run.best_t, run.best_f
    if run.phase == PHASE_HELD:
        open_t, open_f, open_stage = run.open_t, run.open_f, run.open_stage
        out[O_CONTINUED_END] = status
        out[O_FX_MAX] = open_f
        out[O_T_FX_MAX] = open_t
        _fold_phase_peak(run, out)  # the full stage's peak
        if best_f > open_f:
            out[O_FX_PEAK] = best_f
            out[O_T_FX_PEAK] = best_t
            out[O_PEAK_STAGE] = run.stage
        else:
            out[O_FX_PEAK] = open_f
            out[O_T_FX_PEAK] = open_t
            out[O_PEAK_STAGE] = open_stage
        if status == ST_STEP_LIMIT or status == ST_STEP_SIZE_UNDERFLOW or status == ST_NON_FINITE:
            return ST_HELD_PHASE_FAILED
        return run.opening_status
    if (run.n_steps > 0 or status == ST_INFLATED or status == ST_SLACK_LINES
            or not math.isnan(run.open_f)):
        _fold_phase_peak(run, out)  # the whole history's peak (a single phase: its own)
        out[O_FX_MAX] = run.open_f
        out[O_T_FX_MAX] = run.open_t
        out[O_FX_PEAK] = run.open_f
        out[O_T_FX_PEAK] = run.open_t
        out[O_PEAK_STAGE] = run.open_stage
    return status


@njit(**JIT_OPTIONS)
def integrate(p, grid, out, hist, work):
    """:func:`integrate_on_grids` without band grids: the results, and the history on
    ``grid`` into ``hist``. Returns the status code (ST_*) of the opening."""
    no_axis = np.empty(0)
    no_values = (no_axis, no_axis, no_axis, no_axis)
    return integrate_on_grids(p, grid, out, hist, work,
                              CaseBands(no_values, np.ones(N_CASE_SCALES), no_values,
                                        np.empty((0, STEP_ROWS, N_STATE))))


@njit(**JIT_OPTIONS)
def integrate_on_grids(p, grid, out, hist, work, bands):
    """Integrate one case from t* = 0 to full inflation (r_c = 1) or another end; in the
    continued mode, on with the canopy held at r_c = 1 to t* = (1 + post_inflation) t_i*;
    through its reefed stages first, if it has any (below).

    Parameters
    ----------
    p : float64[N_PARAMS], the case (layout P_*).
    grid : float64[m], ascending t* at which to record the history (may be empty).
    out : float64[N_OUT], filled with the results (layout O_*).
    hist : float64[m, N_HIST], filled with the history on ``grid`` (NaN after the end).
    work : float64[N_WORK, N_ROW], scratch space (stages, dense output, states),
        passed in so that a batch allocates it once per block of cases, not per case:
        allocation inside a parallel loop serialises the threads.
    bands : :class:`CaseBands` (grids, scales, values, steps):
    grids : tuple of four ascending float64 grids, in the order G_*: t* (f_x there
        into values[G_T_STAR]); a time unit, grid[i] * scales[CS_TIME_TO_T_STAR] in t*
        (into values[G_TIME]); the same unit at grid[i] *
        scales[CS_TIME_TO_T_STAR_FACTORED] (into values[G_TIME_FACTORED]; may be empty);
        t / t_i*, at grid[i] * t_i* (into values[G_T_NORMALIZED], only for a case that
        inflates), and, where values[G_T_NORMALIZED] is longer, per stage
        (:func:`_replay_stage_bands`).
    scales : float64[N_CASE_SCALES], the case's scales (layout CS_*; the force ones are
        for the caller's counting).
    values : tuple of four float64 arrays, one per band grid and as long; that of t / t_i*
        as long times the segments of t / t_i* (1; or 2 + the reefed stages: the whole
        case, each reefed stage, the full stage).
    steps : float64[k, STEP_ROWS, N_STATE], buffer of the case's steps, kept for the
        band values, which are evaluated once the case has ended (unused without band
        grids). A case of more than k steps leaves work[BAND_CURSOR, C_KEPT] =
        STEPS_OVERFLOW and its band values NaN: the caller integrates the case again
        with a larger buffer (the results are the same).

    Band values are NaN where the case had ended; their evaluations are not counted in
    O_N_RHS, so that the results do not depend on the band grids. A band value is the
    quartic through the force samples of the step that holds its point (f_x at theta =
    0, 1/4, 1/2, 3/4, 1 on its dense output: within 2e-8 of the peak of the model point
    by point), or the model on the dense output in a step cut at an event or
    where the lines go slack.

    Returns the status code (ST_*) of the opening.

    Ends of the opening: full inflation (ST_INFLATED), collapse, stall, t_max, the step
    limit, a failure, or the line force turning negative (ST_SLACK_LINES: the lines
    would be in compression, which inelastic lines cannot carry; located where f_x = 0 on
    the dense output; f_x is checked at the end of every step, so a dip below zero that
    recovers within one step is not seen).

    The continued mode (p[P_MODE] = MODE_CONTINUED, beyond [1]): at full inflation the
    integrator restarts from the projected state (x_f, dx_f/dt*, r_c = 1, dr_c/dt* = 0,
    gamma) on :func:`rhs_held`, with a new first stage (FSAL reset), a new initial step
    and a new peak search, so that no step, dense output or peak bracket spans the switch
    (f_x jumps there: the opening's radial motion stops at once). The projection keeps
    dx_f/dt*: the impulse that stopping the canopy's radial motion would pass through the
    inelastic lines is not modelled. The held phase ends at t* = (1 + post_inflation)
    t_i* (ST_END_REACHED), or earlier at a stall, slack lines, t_max or a failure; its
    end goes to out[O_CONTINUED_END] and the case's status stays ST_INFLATED, unless the
    held phase failed numerically (step limit, step-size underflow, non-finite state):
    then the case's status is ST_HELD_PHASE_FAILED. max_steps counts the steps of both
    phases.

    Reefed stages (p[P_REEF_RADIUS + i - 1], p[P_DISREEF + i - 1]; docs/reefing.md,
    beyond [1]), in both modes: stage i is an opening towards its radius r_r (the
    terminal event r_c = r_r instead of r_c = 1) until its release t* (t_stop =
    min(t_max, release)); at r_c = r_r the state is projected to dr_c/dt* = 0 and the
    canopy held there (PHASE_REEFED: :func:`rhs_held` at r_c = r_r) until the release;
    released, Eqs. 7-10 go on from r_c = r_r, dr_c/dt* = 0 (or, released before r_r was
    reached, from where the canopy is) towards the next stage's radius, or towards
    r_c = 1 after the last (the full stage); each switch restarts the integrator. A
    stage whose release is not after its start (0, or the previous release) is skipped;
    a first stage at or below r0 (tight) starts held at r_r at t* = 0 with f_x that of
    the held canopy at the initial speed. The full stage's held phase lasts
    post_inflation (t_i* - full_t_start). A radius of 1 is the full opening itself
    (reached at r_c = 1, never released; the full stage starts at its start).

    The reefing line is held as a two-sided constraint: its radial force f_r
    (:func:`line_radial_force`) is sampled at the hold's start and at the end of every
    accepted step of the hold (the peak is the largest sample, not located between
    them), and a slack line (f_r < 0, Eq. 9 would pull the canopy in) is not released:
    it shows as a line-force peak at or below zero, and the canopy stays at r_r
    (docs/reefing.md s. 3 lets it move; the kernel does not). max_steps counts the steps
    of every phase.

    Results: O_FX_MAX, O_T_FX_MAX are the paper's f_x0 (the peak up to full inflation,
    or up to the end of a case that did not inflate); O_FX_PEAK, O_T_FX_PEAK the peak
    over the whole history (equal to them in the paper mode); O_*_AT_INFLATION the state
    and f_x at r_c = 1 (from the opening's equations); O_*_END the end of the history;
    from O_REEFED, the stages' (R_*: status REEF_*, start, t* at which r_c reached r_r
    (also for a stage whose case ended while held: status REEF_NOT_REACHED), release,
    peak f_x and its time from the stage's start to its release or the case's end, dx_f/dt*
    at the release, the highest f_r sampled while held and its time), the full stage's
    start and peak (from its start to the end) and the stage of O_FX_PEAK (O_PEAK_STAGE).
    """
    # The run record is a view into ``runs``, which is used to the end (numba frees an
    # array after its last use).
    runs = np.empty(1, dtype=RUN_DTYPE)
    case = CaseIO(p, grid, hist, out)
    band_grids = bands.grids
    status, done = _case_start(case, runs[0], work, bands.values)
    if done:
        return status
    lanes = np.zeros(N_LANE_ROWS * LANES)  # one case in lane 0; the others hold none
    on = (band_grids[G_T_STAR].shape[0] + band_grids[G_TIME].shape[0]
          + band_grids[G_TIME_FACTORED].shape[0] + band_grids[G_T_NORMALIZED].shape[0] > 0)
    while _case_ready(case, runs[0], work):
        load_lane(lanes, 0, p, runs[0], work, False)
        lane_step(lanes)
        if on:
            lane_quarter_forces(lanes)
        _step_finish(lanes, 0, case, runs[0], work, bands.steps, on)
    status = _case_end(p, runs[0], work, out)
    if on and work[BAND_CURSOR, C_KEPT] >= 0.0:
        model = Model(p, runs[0].mu_t, runs[0].inv_fr2)
        n_kept = int(work[BAND_CURSOR, C_KEPT])
        _replay_bands(bands.steps, n_kept, model, out[O_T_INFLATION], band_grids,
                      bands.scales, bands.values)
        _replay_stage_bands(bands.steps, n_kept, model, out, band_grids[G_T_NORMALIZED],
                            bands.values[G_T_NORMALIZED])
    return status


def new_work():
    """Scratch space for :func:`integrate`."""
    return np.empty((N_WORK, N_ROW))


@njit(**JIT_OPTIONS)
def _block_bounds(n, n_blocks, block):
    return (block * n) // n_blocks, ((block + 1) * n) // n_blocks


@njit(**STEP_JIT_OPTIONS)
def _attend_lane(lanes, l, restart, next_case, hi, batch, cases, counting):
    """The scalar side of lane l in :func:`integrate_cases` after lane_advance left it
    something to do: finish its step (ATTEND_FINISH), end its case if it has ended (the
    results, the band values counted), and start the next cases of the block (up to hi)
    until one takes a step, handed to the lane; or none, and the lane is left empty.
    ``restart``: start the lane's case again (after its steps buffer grew). ``batch``
    (:class:`Batch`), ``cases`` (:class:`LaneCases`), ``counting``
    (:class:`BandCounts`).

    Returns the next case of the block to start; or -1 - that when the case's steps
    overflowed the steps buffers (the caller doubles them and calls again with
    ``restart``). Takes the batch's arrays whole and slices them here, without reference
    counting (see :func:`_record_lane_step`)."""
    own_grids = batch.grids.shape[0] > 1
    mine = _lane_values(cases.values, l)
    run = cases.runs[l]
    work = cases.works[l]
    case_of = cases.case_of
    c = case_of[l]
    if restart:
        g = c if own_grids else 0
        _case_start(CaseIO(batch.params[c], batch.grids[g], batch.hists[g], batch.out[c]), run,
                    work, mine)
    elif c >= 0:
        g = c if own_grids else 0
        attention = lanes[LN_ATTENTION * LANES + l]
        _lane_to_run(lanes, l, run, work)
        if attention == ATTEND_FINISH:
            _step_finish(lanes, l,
                         CaseIO(batch.params[c], batch.grids[g], batch.hists[g], batch.out[c]),
                         run, work, cases.steps[l], counting.on)
    # Until lane l holds a case that takes a step: end the one that has ended, start the
    # next.
    while True:
        c = case_of[l]
        if c < 0:
            if next_case >= hi:
                break
            c = next_case
            next_case += 1
            case_of[l] = c
            g = c if own_grids else 0
            code, done = _case_start(
                CaseIO(batch.params[c], batch.grids[g], batch.hists[g], batch.out[c]), run, work,
                mine)
            if done:
                batch.status[c] = code
                if counting.on:
                    _pend_case(mine, counting.case_scales[c], counting)
                case_of[l] = -1
                continue
        g = c if own_grids else 0
        if _case_ready(CaseIO(batch.params[c], batch.grids[g], batch.hists[g], batch.out[c]), run,
                       work):
            break
        code = _case_end(batch.params[c], run, work, batch.out[c])
        if work[BAND_CURSOR, C_KEPT] == STEPS_OVERFLOW:
            return -1 - next_case
        batch.status[c] = code
        if counting.on:
            model = Model(batch.params[c], run.mu_t, run.inv_fr2)
            n_kept = int(work[BAND_CURSOR, C_KEPT])
            _replay_bands(cases.steps[l], n_kept, model, batch.out[c, O_T_INFLATION],
                          counting.grids, counting.case_scales[c], mine)
            _replay_stage_bands(cases.steps[l], n_kept, model, batch.out[c],
                                counting.grids[G_T_NORMALIZED], mine[G_T_NORMALIZED])
            _pend_case(mine, counting.case_scales[c], counting)
        case_of[l] = -1
    if case_of[l] >= 0:
        load_lane(lanes, l, batch.params[case_of[l]], run, work, True)
    else:
        lanes[LN_ATTENTION * LANES + l] = ATTEND_FINISH
    return next_case


@njit(**JIT_OPTIONS)
def integrate_cases(batch, lo, hi, counting, steps_capacity):
    """Integrate cases lo..hi-1 of the :class:`Batch`, LANES at a time (:func:`lane_step`),
    each lane taking the next case as soon as its own ends: the results into
    batch.out[i] and batch.status[i]; the history of case i on batch.grids[i] into
    batch.hists[i] (grids and hists have a row per case, or one row with no points for
    no history); with ``counting.on`` (:class:`BandCounts`), the band values of every
    case (on counting.grids, see :func:`integrate_on_grids`; counting.case_scales[i] case
    i's, CS_*) added to the histograms counting.counts (B_*, NEAR_COUNT_DTYPE[n_grid, n_edges + 2]
    each) over counting.edges (E_*).

    ``steps_capacity``: the steps that a lane's buffer holds at first (for the band
    values); a case that needs more doubles the buffers and is integrated again (with the
    same results).
    """
    band_grids = counting.grids
    lanes = np.zeros(N_LANE_ROWS * LANES)
    values = (np.empty((LANES, band_grids[G_T_STAR].shape[0])),
              np.empty((LANES, band_grids[G_TIME].shape[0])),
              np.empty((LANES, band_grids[G_TIME_FACTORED].shape[0])),
              # as many values as the histograms' rows: a segment per t / t_i axis
              np.empty((LANES, counting.counts[B_T_NORMALIZED_FX].shape[0])))
    steps = np.empty((LANES, max(steps_capacity, 1) if counting.on else 1, STEP_ROWS, N_STATE))
    cases = LaneCases(np.full(LANES, -1, dtype=np.int64), np.zeros((LANES, N_WORK, N_ROW)),
                      np.zeros(LANES, dtype=RUN_DTYPE), steps, values)
    case_of = cases.case_of
    # A step on history grids is recorded lane by lane; the steps kept for the bands, for
    # every lane at once.
    records = batch.grids.shape[1] > 0
    next_case = lo
    while True:
        n_active = 0
        if counting.on:
            lane_keep_steps(lanes, case_of, cases.works, cases.steps)
        for l in range(LANES):
            c = case_of[l]
            if c >= 0 and records and lanes[LN_OK * LANES + l] == LANE_ORDINARY:
                _record_lane_step(lanes, l, c, batch, cases)
            if c >= 0 and lanes[LN_ATTENTION * LANES + l] == ATTEND_NONE:
                n_active += 1  # lane_advance took the step and the next one is ready
                continue
            restart = False
            while True:
                after = _attend_lane(lanes, l, restart, next_case, hi, batch, cases, counting)
                if after >= 0:
                    next_case = after
                    break
                # The case's steps overflowed the buffers: double them and start it again.
                next_case = -1 - after
                steps = cases.steps
                larger = np.empty((LANES, 2 * steps.shape[1], STEP_ROWS, N_STATE))
                larger[:, :steps.shape[1]] = steps
                cases = LaneCases(case_of, cases.works, cases.runs, larger, values)
                restart = True
            if case_of[l] >= 0:
                n_active += 1
        if n_active == 0:
            if counting.on:
                _count_pending(counting)
            return
        lane_step(lanes)
        if counting.on:
            lane_quarter_forces(lanes)
        lane_advance(lanes)


@njit(parallel=True, nogil=True, **JIT_OPTIONS)
def integrate_batch_bands(params, band_grids, case_scales, edges, out, status, counts,
                          steps_capacity):
    """As :func:`integrate_batch`, and the force of every case on the band grids counted
    in the band histograms, all in one integration per case.

    Parameters beyond :func:`integrate_batch`'s: the band grids (a tuple in the order
    G_*, see :func:`integrate_on_grids`), the cases' scales (float64[n, N_CASE_SCALES],
    CS_*), the bin edges (a tuple in the order E_*: f_x, the force, ln of the factored
    force, the last with fewer than two edges for no factored bands), and the
    histograms (a tuple in the order B_*, int64[n_blocks, n_grid, n_edges + 2] each, a
    factored one with no grid points where there are none; those of t / t_i* with a
    segment of n_grid rows per t / t_i* axis, :func:`_replay_stage_bands`, their count
    set by their rows), to which block b adds its
    cases' counts in counts[B_*][b] (added to, not reset; counted first in uint16
    histograms of the block's own, :data:`NEAR_COUNT_DTYPE`). The block count is theirs.
    Integer counts add exactly, so their sum over blocks is the same for any block or
    thread count. ``steps_capacity``: the opening's steps that a lane's buffer holds at
    first (STEPS_CAPACITY; doubled, and the case integrated again, for an opening that
    needs more). Releases the GIL: several Python threads may run it at once (each on
    its own arrays), with a threading layer that allows it (omp, tbb).
    """
    n = params.shape[0]
    n_blocks = counts[B_T_STAR_FX].shape[0]
    batch = Batch(params, np.empty((1, 0)), np.empty((1, 0, N_HIST)), out, status)
    rows = 0
    for b in range(N_BANDS):
        rows += counts[b].shape[1]
    for block in prange(n_blocks):
        lo, hi = _block_bounds(n, n_blocks, block)
        counting = BandCounts(True, band_grids, case_scales, edges, _near_counts(counts, block),
                              np.empty((PENDING_CASES, rows), dtype=NEAR_COUNT_DTYPE),
                              np.zeros(1, dtype=np.int64))
        for start in range(lo, hi, NEAR_COUNT_CASES):
            integrate_cases(batch, start, min(hi, start + NEAR_COUNT_CASES), counting,
                            steps_capacity)
            _flush_near_counts(counting.counts, counts, block)


@njit(**JIT_OPTIONS)
def _near_counts(counts, block):
    """Zero uint16 histograms shaped as block ``block``'s of ``counts`` (B_*): a case adds
    one to one slot of every row, so they hold NEAR_COUNT_CASES cases' counts exactly, in
    a quarter of int64's memory (the histograms' memory traffic is most of the counting's
    cost, benchmarks/README.md)."""
    return (np.zeros(counts[B_T_STAR_FX][block].shape, dtype=NEAR_COUNT_DTYPE),
            np.zeros(counts[B_TIME_FORCE][block].shape, dtype=NEAR_COUNT_DTYPE),
            np.zeros(counts[B_T_NORMALIZED_FX][block].shape, dtype=NEAR_COUNT_DTYPE),
            np.zeros(counts[B_T_NORMALIZED_FORCE][block].shape, dtype=NEAR_COUNT_DTYPE),
            np.zeros(counts[B_TIME_FORCE_FACTORED][block].shape, dtype=NEAR_COUNT_DTYPE),
            np.zeros(counts[B_T_NORMALIZED_FORCE_FACTORED][block].shape, dtype=NEAR_COUNT_DTYPE))


@njit(**JIT_OPTIONS)
def _flush_near_counts(near, counts, block):
    """Add the uint16 histograms ``near`` (:func:`_near_counts`) to block ``block``'s int64
    ones of ``counts`` and zero them."""
    for b in range(N_BANDS):
        near_b = near[b]
        far_b = counts[b][block]
        for g in range(near_b.shape[0]):
            for s in range(near_b.shape[1]):
                far_b[g, s] += near_b[g, s]
                near_b[g, s] = 0


@njit(**JIT_OPTIONS)
def integrate_batch(params, out, status, n_blocks):
    """Integrate every row of ``params`` (n, N_PARAMS) in parallel over blocks of cases
    (:func:`integrate_batch_history` without a history).

    Each case is independent and computed the same way whatever its lane, block or the
    thread count, so the results are bit-identical for any number of threads.
    """
    integrate_batch_history(params, np.empty((1, 0)), out, status, np.empty((1, 0, N_HIST)),
                            n_blocks)


@njit(parallel=True, **JIT_OPTIONS)
def integrate_batch_history(params, grids, out, status, hist, n_blocks):
    """As :func:`integrate_batch`, and the history of case i on grids[i] (n, m) into
    hist[i] (n, m, N_HIST)."""
    n = params.shape[0]
    no_axis = np.empty(0)
    no_grids = (no_axis, no_axis, no_axis, no_axis)
    no_counts = np.zeros((0, 2), dtype=NEAR_COUNT_DTYPE)  # integrate_cases' one type of counts
    for block in prange(n_blocks):
        lo, hi = _block_bounds(n, n_blocks, block)
        integrate_cases(Batch(params, grids, hist, out, status), lo, hi,
                        BandCounts(False, no_grids, np.ones((1, N_CASE_SCALES)),
                                   (no_axis, no_axis, no_axis),
                                   (no_counts, no_counts, no_counts, no_counts, no_counts,
                                    no_counts), no_counts, np.zeros(1, dtype=np.int64)),
                        0)
