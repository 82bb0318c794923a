"""The band pass's entry to the compiled kernel: the histograms of every case's force on
band grids, counted in its one integration (:func:`pipeline.model.kernel.integrate_batch_bands`,
whose tuples of grids, scales, edges and counts this assembles by the kernel's named
slots). Served through :mod:`pipeline.model.api`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.model import kernel as _k

__all__ = ["FactoredBands", "new_band_counts", "run_kernel_bands"]


def new_band_counts(n_grid: int, n_edges: int) -> np.ndarray:
    """Zero band histograms for :func:`inflate_batch_bands`: int64 of shape (blocks,
    n_grid, n_edges + 2), one block per numba thread (a block's cases add to its own
    counts; their sum does not depend on the block count)."""
    import numba

    return np.zeros((numba.get_num_threads(), n_grid, n_edges + 2), dtype=np.int64)


@dataclass(frozen=True)
class FactoredBands:
    """The force with each case's model-form factors on its history, for
    :func:`inflate_batch_bands`: case i's force times force_factor[i], at time grid_time
    / time_factor[i] of the model's history (its time stretched by the factor), counted
    as ln(force) over ``log_force_edges`` (ascending edges of ln of the force's unit, e.g.
    ln [N]); a force at or below zero counts in the underflow."""

    force_factor: np.ndarray
    time_factor: np.ndarray
    log_force_edges: np.ndarray


def run_kernel_bands(params: np.ndarray, grid_t_star: np.ndarray, grid_time: np.ndarray,
                     time_to_t_star: np.ndarray, grid_t_normalized: np.ndarray,
                     force_scale: np.ndarray, fx_edges: np.ndarray, force_edges: np.ndarray,
                     counts: Sequence[np.ndarray], out: np.ndarray | None = None,
                     status: np.ndarray | None = None, factored: FactoredBands | None = None,
                     stage_axes: int = 0,
                     steps_capacity: int = _k.STEPS_CAPACITY) -> tuple[np.ndarray, np.ndarray]:
    """The band kernel of :func:`inflate_batch_bands` (whose arguments these are) on a
    parameter matrix (:func:`batch_parameters`); returns (results, status codes) as
    :func:`run_kernel`, written into ``out`` (float64, C-contiguous (n, N_OUT)) and
    ``status`` (int64 (n,)) when given (rows of a larger table, without a copy).
    ``steps_capacity``: the steps a lane's buffer holds at first (the results and counts
    do not depend on it). ``stage_axes``: the per-stage t / t_i axes counted after the
    whole case's, 0 or the cases' reefed stages + 1 (each reefed stage's, then the full
    stage's; :func:`pipeline.model.kernel._replay_stage_bands`): the t / t_i histograms
    then have (1 + stage_axes) x len(grid_t_normalized) rows, an axis after another."""
    params = np.ascontiguousarray(params, dtype=float)
    n = params.shape[0]
    if out is None or status is None:
        out, status = np.empty((n, _k.N_OUT)), np.empty(n, dtype=np.int64)
    if out.shape != (n, _k.N_OUT) or out.dtype != np.float64 or not out.flags.c_contiguous \
            or status.shape != (n,) or status.dtype != np.int64 or not status.flags.c_contiguous:
        raise ValueError(f"out, status: expected C-contiguous float64 {(n, _k.N_OUT)} and int64 "
                         f"({n},), got {out.dtype} {out.shape} and {status.dtype} {status.shape}")
    t_star, time, t_normalized = (np.ascontiguousarray(a, dtype=float)
                                  for a in (grid_t_star, grid_time, grid_t_normalized))
    scales = np.empty((n, _k.N_CASE_SCALES))
    scales[:, _k.CS_TIME_TO_T_STAR] = time_to_t_star
    scales[:, _k.CS_FORCE] = force_scale
    if factored is None:
        scales[:, _k.CS_TIME_TO_T_STAR_FACTORED] = 1.0
        scales[:, _k.CS_FORCE_FACTORED] = 1.0
        time_factored, log_edges = np.empty(0), np.empty(0)
    else:
        # t* of the factored history at grid time tau is the model's at tau / time factor
        scales[:, _k.CS_TIME_TO_T_STAR_FACTORED] = scales[:, _k.CS_TIME_TO_T_STAR] / factored.time_factor
        scales[:, _k.CS_FORCE_FACTORED] = scales[:, _k.CS_FORCE] * factored.force_factor
        time_factored = time
        log_edges = np.ascontiguousarray(factored.log_force_edges, dtype=float)
    edges = tuple(np.ascontiguousarray(e, dtype=float) for e in (fx_edges, force_edges)) + (log_edges,)
    slot_limit = np.iinfo(_k.NEAR_COUNT_DTYPE).max - 1  # a slot is NEAR_COUNT_DTYPE; n_edges + 2 slots
    if any(e.size > slot_limit for e in edges):
        raise ValueError(f"edges: at most {slot_limit} bin edges a band (its slots are "
                         f"{np.dtype(_k.NEAR_COUNT_DTYPE).name}), got {[e.size for e in edges]}")
    if stage_axes not in (0, *range(2, _k.REEFED_STAGES + 2)):
        raise ValueError(f"stage_axes: expected 0 or 2 to {_k.REEFED_STAGES + 1} (the reefed stages + 1), "
                         f"got {stage_axes!r}")
    normalized_rows = (1 + stage_axes) * t_normalized.size
    expected = [(t_star.size, edges[0].size), (time.size, edges[1].size),
                (normalized_rows, edges[0].size), (normalized_rows, edges[1].size)]
    if factored is not None:
        expected += [(time.size, log_edges.size), (normalized_rows, log_edges.size)]
    if len(counts) != len(expected):
        raise ValueError(f"counts: expected {len(expected)} arrays, got {len(counts)}")
    blocks = counts[0].shape[0]
    for array, (n_grid, n_edges) in zip(counts, expected, strict=True):
        if array.dtype != np.int64 or array.shape != (blocks, n_grid, n_edges + 2) \
                or not array.flags.c_contiguous:
            raise ValueError(f"counts: expected C-contiguous int64 of shape "
                             f"{(blocks, n_grid, n_edges + 2)}, got {array.dtype} {array.shape}")
    no_counts = np.zeros((blocks, 0, 2), dtype=np.int64)
    all_counts = tuple(counts) + (no_counts,) * (_k.N_BANDS - len(counts))
    if n:
        _k.integrate_batch_bands(params, (t_star, time, time_factored, t_normalized), scales,
                                 edges, out, status, all_counts, steps_capacity)
    return out, status
