"""Force-history bands: histogram counts of the force history of every case on common
grids (:class:`pipeline.stats.QuantileBands`), chunk by chunk, counted in the kernel's
single integration of each case (:func:`pipeline.model.api.inflate_batch_bands`).

In the continued mode each history runs through full inflation and the held phase after
it, to t* = (1 + post_inflation) t_i*: the time axes reach (1 + post_inflation) times the
longest pilot inflation, and the t / t_i axis runs to 1 + post_inflation, so that every
case counts at every grid point up to its own end (a case that ends earlier, stalled or
with slack lines, or whose t_i* exceeds the pilot's longest, counts up to its end only).
In the paper mode the histories stop at r_c = 1, the time axes reach 1.5 times the longest
pilot inflation and t / t_i runs to 1.

Determinism: the grids and bins are fixed before any chunk runs, from the first cases of
the file (the pilot), whatever the chunk size; histogram counts add exactly, so the
merged bands are the same for any chunking, thread count or engine.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pipeline.errors import InputError
from pipeline.model import api as model_api
from pipeline.model.inputs import DEFAULT_MODE, DEFAULT_POST_INFLATION
from pipeline.montecarlo.evaluate import (
    Columns,
    LabelledColumns,
    case_result_labels,
    model_columns,
    simulate_case_columns,
)
from pipeline.montecarlo.store import case_count, read_case_columns
from pipeline.physics.dimensional import force_scale
from pipeline.stats.quantile_bands import QuantileBands

if TYPE_CHECKING:  # simulate runs on columns, without pandas
    import pandas as pd

#: The force-history bands: (axis, quantity).
BAND_PAIRS = [("t_star", "f_x"), ("time_s", "force_N"), ("t_normalized", "f_x"),
              ("t_normalized", "force_N")]
PILOT_CASES = 2000
#: The fields of each band in a bands part (:func:`band_part`); the simulation's plan
#: names them, so that parts stored otherwise are computed again, not merged.
BAND_PART_FIELDS = ("edges", "slots", "n_cases")


@dataclass(frozen=True)
class BandGrids:
    """Common grids and histogram edges for the force-history bands (fixed per run), and
    the model's mode whose histories they summarise."""

    t_star_max: float
    time_s_max: float
    fx_max: float
    force_N_max: float
    band_points: int
    band_points_normalized: int
    band_bins: int
    mode: str = DEFAULT_MODE
    post_inflation: float = DEFAULT_POST_INFLATION

    @property
    def t_normalized_max(self) -> float:
        """End of the t / t_i axis [-]: 1, or 1 + post_inflation in the continued mode."""
        return 1.0 + self.post_inflation if self.mode == "continued" else 1.0

    def axis(self, name: str) -> np.ndarray:
        """Grid of an axis: t* [-], time [s] or t / t_i [-]."""
        if name == "t_star":
            return np.linspace(0.0, self.t_star_max, self.band_points)
        if name == "time_s":
            return np.linspace(0.0, self.time_s_max, self.band_points)
        return np.linspace(0.0, self.t_normalized_max, self.band_points_normalized)

    def edges(self, quantity: str) -> np.ndarray:
        """Histogram bin edges of f_x [-] or of force [N]."""
        top = self.fx_max if quantity == "f_x" else self.force_N_max
        return np.linspace(0.0, top, self.band_bins + 1)


def band_grids_from_pilot(cases_path: str | os.PathLike, band_points: int,
                          band_points_normalized: int, band_bins: int,
                          mode: str = DEFAULT_MODE,
                          post_inflation: float = DEFAULT_POST_INFLATION) -> BandGrids:
    """Band extents from the first cases of the file (the same for any chunking).

    Time axes reach 1.5 times the longest pilot inflation in the paper mode, (1 +
    post_inflation) times it in the continued mode (the end of the longest pilot
    history); force bins twice the largest pilot peak (over the whole history). Values
    beyond them are counted as overflow in the bands.
    """
    n = min(case_count(cases_path), PILOT_CASES)
    pilot = simulate_case_columns(read_case_columns(cases_path, np.arange(n)), mode, post_inflation)
    ok = pilot["status"] == "inflated"
    if not ok.any():
        return BandGrids(1.0, 1.0, 1.0, 1.0, band_points, band_points_normalized, band_bins,
                         mode, post_inflation)

    def top(name):
        values = pilot[name][ok].astype(float)
        finite = values[np.isfinite(values)]
        return float(finite.max()) if finite.size and finite.max() > 0 else 1.0

    reach = 1.0 + post_inflation if mode == "continued" else 1.5
    return BandGrids(
        t_star_max=reach * top("t_inflation"), time_s_max=reach * top("inflation_time_s"),
        fx_max=2.0 * top("fx_peak"), force_N_max=2.0 * top("peak_force_N"),
        band_points=band_points, band_points_normalized=band_points_normalized,
        band_bins=band_bins, mode=mode, post_inflation=post_inflation,
    )


def time_to_t_star(cases: Columns) -> np.ndarray:
    """t* per second of every case, V0 / R_p [1/s] (NaN for a dimensionless case)."""
    return np.asarray(cases["velocity_m_s"], dtype=float) / np.asarray(cases["rp_m"], dtype=float)


def new_chunk_counts(grids: BandGrids) -> list[np.ndarray]:
    """Zero per-block histograms of the bands of :data:`BAND_PAIRS`, in that order
    (:func:`pipeline.model.api.new_band_counts`)."""
    return [model_api.new_band_counts(len(grids.axis(axis)), grids.band_bins + 1)
            for axis, _ in BAND_PAIRS]


def simulate_with_bands(cases: pd.DataFrame, grids: BandGrids,
                        counts: list[np.ndarray]) -> pd.DataFrame:
    """The results of ``cases`` (:func:`pipeline.montecarlo.evaluate.simulate_cases`'s),
    and their force histories on the band grids added to ``counts``
    (:func:`new_chunk_counts`), from one integration per case in the grids' mode
    (:class:`BandPass` on all the cases at once)."""
    band_pass = BandPass(cases, grids)
    band_pass.run(0, band_pass.n_cases, counts)
    import pandas as pd

    return pd.DataFrame(model_api.as_text(band_pass.results()))


class BandPass:
    """The one integration of every case of a table, with its force on the band grids,
    run block by block: any blocks of cases, in any order and on any thread (each with
    counts of its own or in turn), each block's results written in place.

    The bands take the model's force: f_x, and f_x q0 S_p [N] (without the model-form
    factors, which apply to the scalar loads only). On the time axis [s] a case's t* is
    t V0 / R_p; on t / t_i, t is in units of the case's own t_i*, so that a case that
    does not inflate has no value there.
    """

    def __init__(self, cases: Columns, grids: BandGrids) -> None:
        self.cases, self.grids = cases, grids
        self.params = model_api.batch_parameters(model_columns(cases), mode=grids.mode,
                                                 post_inflation=grids.post_inflation)
        self.n_cases = self.params.shape[0]
        self.axes = [grids.axis(a) for a in ("t_star", "time_s", "t_normalized")]
        self.edges = [grids.edges("f_x"), grids.edges("force_N")]
        self.to_t_star, self.scale = time_to_t_star(cases), force_scale(cases)
        self.out, self.status = model_api.new_results(self.n_cases)

    def run(self, lo: int, hi: int, counts: list[np.ndarray]) -> None:
        """Integrate cases lo..hi-1, their band values added to ``counts``
        (:func:`new_chunk_counts`)."""
        t_star, time_s, t_normalized = self.axes
        model_api.run_kernel_bands(self.params[lo:hi], t_star, time_s, self.to_t_star[lo:hi],
                                   t_normalized, self.scale[lo:hi], *self.edges, counts,
                                   self.out[lo:hi], self.status[lo:hi])

    def results(self) -> LabelledColumns:
        """The results of every case, once every block has run
        (:func:`pipeline.montecarlo.evaluate.case_result_labels`)."""
        return case_result_labels(self.cases, self.out, self.status)


def bands_from_counts(grids: BandGrids, counts: list[np.ndarray],
                      n_cases: int) -> dict[str, QuantileBands]:
    """The accumulators of :data:`BAND_PAIRS` from per-block histograms of ``n_cases``
    cases (blocks added in order; integer sums are exact)."""
    return {f"{axis}/{qty}": QuantileBands.from_counts(grids.edges(qty), blocks.sum(axis=0),
                                                       n_cases)
            for (axis, qty), blocks in zip(BAND_PAIRS, counts, strict=True)}


def band_part(grids: BandGrids, counts: list[np.ndarray], n_cases: int) -> dict[str, np.ndarray]:
    """A chunk's bands as a bands part stores them: per band "<axis>/<quantity>" of
    :data:`BAND_PAIRS`, its bin ``edges``, its histograms summed over the blocks
    (``slots``, per grid point [underflow, bins, overflow, NaN], the layout of
    :meth:`pipeline.stats.QuantileBands.from_counts`) and ``n_cases``. The slots take the
    smallest unsigned type that holds them (uint16 for a chunk of under 65,536 cases, a
    quarter of int64's bytes to write and to read back)."""
    part = {}
    for (axis, qty), blocks in zip(BAND_PAIRS, counts, strict=True):
        slots = blocks[0] if len(blocks) == 1 else blocks.sum(axis=0)  # one block: no copy
        part[f"{axis}/{qty}/edges"] = grids.edges(qty)
        part[f"{axis}/{qty}/slots"] = slots.astype(np.min_scalar_type(int(slots.max(initial=0))))
        part[f"{axis}/{qty}/n_cases"] = np.asarray(n_cases, dtype=np.int64)
    return part


def merged_bands(bands_dir: str | os.PathLike) -> dict[str, QuantileBands]:
    """The force-history accumulators of every chunk (parts of :func:`band_part`),
    merged (exact, order independent)."""
    merged: dict[str, QuantileBands] = {}
    for part in sorted(Path(bands_dir).glob("part-*.npz")):
        with np.load(part) as data:
            grouped: dict[str, dict[str, np.ndarray]] = {}
            for name in data.files:
                key, field = name.rsplit("/", 1)
                grouped.setdefault(key, {})[field] = data[name]
        for key, arrays in grouped.items():
            if set(arrays) != set(BAND_PART_FIELDS):
                raise InputError(f"{part}: {key}: expected the fields {', '.join(BAND_PART_FIELDS)}, "
                                 f"got {', '.join(sorted(arrays))} (rerun simulate)")
            acc = QuantileBands.from_counts(arrays["edges"], arrays["slots"], int(arrays["n_cases"]))
            merged[key] = acc if key not in merged else merged[key].merge(acc)
    return merged
