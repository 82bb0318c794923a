"""Force-history bands: histogram counts of the force history of every case on common
grids (:class:`pipeline.stats.QuantileBands`), chunk by chunk, counted in the kernel's
single integration of each case (:func:`pipeline.model.api.inflate_batch_bands`).

A reefed experiment's bands run over the whole sequence on t* and on time; on t / t_i
they run both over the whole case (t_i its time to full inflation from line stretch) and
per stage (axes ``t_normalized_reefed_1``, ..., ``t_normalized_full``): stage k's force
at (t - its start) / its own inflation time, from its start to its release (the full
stage's to the case's end), so that each stage's opening, whatever its start, lies on
[0, 1] of its own axis. A stage with no inflation time of its own (skipped, tight,
released before reached) counts as NaN there ("the case had ended").

In the continued mode each history runs through full inflation and the held phase after
it, to t* = (1 + post_inflation) t_i*: the time axes reach (1 + post_inflation) times the
longest pilot inflation, and the t / t_i axis runs to 1 + post_inflation, so that every
case counts at every grid point up to its own end (a case that ends earlier, stalled or
with slack lines, or whose t_i* exceeds the pilot's longest, counts up to its end only).
In the paper mode the histories stop at r_c = 1, the time axes reach 1.5 times the longest
pilot inflation and t / t_i runs to 1.

Two kinds of force bands
------------------------
- The model alone (quantities ``f_x`` and ``force_N``): f_x and f_x q0 S_p [N] of each
  case's history, without its model-form factors. Linear bins from zero to twice the
  largest model peak of the pilot (``peak_force_model_N``, not the factored
  ``peak_force_N``), so that a bin is 1 / band_bins of twice the model's peak.
- With the model form (quantity ``force_factored_N``), the envelope a user holds against
  ``design_load_N``: each case's force times its own force factor F_i, on its history
  with time stretched by its time factor T_i, F_i f(t / T_i) q0 S_p [N], the history whose
  peak and inflation time are the case's ``peak_force_N`` and ``inflation_time_s``. On
  t / t_i the stretch cancels (t_i is stretched alike), so there it is F_i times the
  model's force at the same t / t_i. It is counted on the model's time grid (sized from
  the model's inflation times; a case stretched beyond it is counted up to the grid's
  end). Where no case has a factor other than 1 (no model form, or a type with no
  design load, whose factor columns are 1.0) these bands equal the model's force_N
  bands and are not counted (``BandGrids.factored`` False): readers say so.

Bins under heavy tails: the factor is log-Student-t, possibly of 2 degrees of freedom,
so the factored bands are histograms of ln(force): uniform in ln over [ln(lo), ln(hi)],
lo = FACTORED_LOW_FRACTION times the smallest factored peak of the pilot, hi = twice its
largest, with ``ceil(ln(hi / lo) / ln(1 + r))`` bins for the stated relative accuracy r
(``band_relative_accuracy``). Each percentile read inside the bins is within a factor
1 + r of the inverted-CDF sample percentile of the factored histories (the accuracy
bound of :class:`pipeline.stats.QuantileBands`, in ln); one that falls below lo or above
hi is NaN ("below / above the binned range"), with the underflow and overflow counts
beside it, never an edge.

Determinism: the grids and bins are fixed before any chunk runs, from the first cases of
the file (the pilot) and the factor columns of all its cases, whatever the chunk size;
histogram counts add exactly, so the merged bands are the same for any chunking, thread
count or engine.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pipeline import io
from pipeline.errors import InputError
from pipeline.model import api as model_api
from pipeline.model.inputs import (
    BAND_BINS_MAX,
    DEFAULT_MODE,
    DEFAULT_POST_INFLATION,
    NORMALIZED_AXIS,
    REEFED_STAGES_MAX,
    stage_normalized_axes,
)
from pipeline.montecarlo.evaluate import (
    Columns,
    LabelledColumns,
    case_result_labels,
    model_columns,
    simulate_case_columns,
)
from pipeline.montecarlo.store import case_count, read_case_columns
from pipeline.physics.dimensional import force_scale
from pipeline.physics.model_form import FACTORED_QUANTITY, MODEL_FORM_INPUTS, case_factor
from pipeline.stats.quantile_bands import QuantileBands

if TYPE_CHECKING:  # simulate runs on columns, without pandas
    import pandas as pd

#: The force-history bands of the model alone: (axis, quantity), in the kernel's order.
MODEL_BAND_PAIRS = [("t_star", "f_x"), ("time_s", "force_N"), ("t_normalized", "f_x"),
                    ("t_normalized", "force_N")]
#: The bands of the force with the model form (counted as ln of it), in the kernel's order.
FACTORED_BAND_PAIRS = [("time_s", FACTORED_QUANTITY), ("t_normalized", FACTORED_QUANTITY)]
#: Every band a run can have, in the kernel's order.
BAND_PAIRS = MODEL_BAND_PAIRS + FACTORED_BAND_PAIRS
PILOT_CASES = 2000
#: Relative accuracy of the factored bands by default (band_relative_accuracy) [-].
DEFAULT_RELATIVE_ACCURACY = 0.005
#: Low end of the factored bands' bins over the smallest factored peak of the pilot [-].
FACTORED_LOW_FRACTION = 1e-3
#: The fields of each band in a bands part (:func:`band_part`); the simulation's plan
#: names them, so that parts stored otherwise are computed again, not merged.
BAND_PART_FIELDS = ("edges", "slots", "n_cases")


def reefed_stage_count(cases: Columns) -> int:
    """The reefed stages of a table of cases: the last stage i whose reefed radius
    ``reef_radius_i`` is given (not NaN) for some case (0 unreefed)."""
    count = 0
    for i in range(1, REEFED_STAGES_MAX + 1):
        name = f"reef_radius_{i}"
        if name in cases and bool(np.any(~np.isnan(np.asarray(cases[name], dtype=float)))):
            count = i
    return count


@dataclass(frozen=True)
class BandGrids:
    """Common grids and histogram edges for the force-history bands (fixed per run), and
    the model's mode whose histories they summarise.

    ``factored``: whether the bands of the force with the model form are counted (some
    case has a factor other than 1); their bins are ``factored_bins`` uniform ones in
    ln(force [N]) from ``log_force_factored_min`` to ``log_force_factored_max``.
    ``reefed_stages``: the cases' reefed stages, each of which, and the full stage,
    gets t / t_i axes of its own (:func:`stage_normalized_axes`).
    """

    t_star_max: float
    time_s_max: float
    fx_max: float
    force_N_max: float
    band_points: int
    band_points_normalized: int
    band_bins: int
    mode: str = DEFAULT_MODE
    post_inflation: float = DEFAULT_POST_INFLATION
    factored: bool = False
    log_force_factored_min: float = 0.0
    log_force_factored_max: float = 1.0
    factored_bins: int = 1
    reefed_stages: int = 0

    @property
    def normalized_axes(self) -> tuple[str, ...]:
        """The t / t_i axes, in the order of the kernel's segments: the whole case's, then
        each stage's (reefed experiments)."""
        return (NORMALIZED_AXIS, *stage_normalized_axes(self.reefed_stages))

    @property
    def stage_axes(self) -> int:
        """The per-stage t / t_i axes the kernel counts after the whole case's
        (:func:`pipeline.model.band_pass.run_kernel_bands`)."""
        return len(self.normalized_axes) - 1

    @property
    def stored_pairs(self) -> list[tuple[str, str]]:
        """The bands as stored and reported: :attr:`pairs` with each t / t_i band once per
        t / t_i axis (:attr:`normalized_axes`)."""
        return [(a, qty) for axis, qty in self.pairs
                for a in (self.normalized_axes if axis == NORMALIZED_AXIS else (axis,))]

    @property
    def t_normalized_max(self) -> float:
        """End of the t / t_i axis [-]: 1, or 1 + post_inflation in the continued mode."""
        return 1.0 + self.post_inflation if self.mode == "continued" else 1.0

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """The bands of this run: (axis, quantity), in the kernel's order."""
        return BAND_PAIRS if self.factored else MODEL_BAND_PAIRS

    @property
    def factored_relative_accuracy(self) -> float:
        """Bound on |band / sample percentile - 1| of the factored bands [-]: the ratio of
        neighbouring edges, less 1."""
        return math.expm1((self.log_force_factored_max - self.log_force_factored_min)
                          / self.factored_bins)

    def axis(self, name: str) -> np.ndarray:
        """Grid of an axis: t* [-], time [s] or a t / t_i axis [-] (the whole case's or a
        stage's: the same grid)."""
        if name == "t_star":
            return np.linspace(0.0, self.t_star_max, self.band_points)
        if name == "time_s":
            return np.linspace(0.0, self.time_s_max, self.band_points)
        if name not in self.normalized_axes:
            raise ValueError(f"axis: expected t_star, time_s or one of {', '.join(self.normalized_axes)}, got {name!r}")
        return np.linspace(0.0, self.t_normalized_max, self.band_points_normalized)

    def edges(self, quantity: str) -> np.ndarray:
        """Histogram bin edges of f_x [-] or of force [N], or of ln(factored force [N])."""
        if quantity == FACTORED_QUANTITY:
            return np.linspace(self.log_force_factored_min, self.log_force_factored_max,
                               self.factored_bins + 1)
        top = self.fx_max if quantity == "f_x" else self.force_N_max
        return np.linspace(0.0, top, self.band_bins + 1)


def model_form_applies(cases_path: str | os.PathLike) -> bool:
    """Whether some case of the file has a model-form factor other than 1 (NaN counts as
    other), in any column of :data:`pipeline.physics.model_form.MODEL_FORM_INPUTS`."""
    import pyarrow.parquet as pq

    pf = pq.ParquetFile(cases_path)  # read_table's dataset layer would import pandas
    present = [c for c in MODEL_FORM_INPUTS if c in pf.schema_arrow.names]
    for group in range(pf.num_row_groups if present else 0):
        table = pf.read_row_group(group, columns=present, use_threads=False)
        if any(bool(np.any(io.column_values(table.column(c)) != 1.0)) for c in present):
            return True
    return False


def factored_log_range(peaks_N: np.ndarray, relative_accuracy: float) -> tuple[float, float, int]:
    """(ln lo, ln hi, bins) of the factored bands from the factored peaks [N] of the
    pilot's inflated cases: lo = FACTORED_LOW_FRACTION x the smallest positive peak, hi =
    2 x the largest, and enough uniform bins in ln for neighbouring edges within a factor
    1 + ``relative_accuracy`` [-]."""
    if not 0.0 < relative_accuracy < 1.0:
        raise InputError(f"band_relative_accuracy: expected a number in (0, 1), got {relative_accuracy!r}")
    finite = peaks_N[np.isfinite(peaks_N) & (peaks_N > 0.0)]
    low, high = (float(finite.min()), float(finite.max())) if finite.size else (1.0, 1.0)
    log_lo, log_hi = math.log(FACTORED_LOW_FRACTION * low), math.log(2.0 * high)
    bins = max(1, math.ceil((log_hi - log_lo) / math.log1p(relative_accuracy)))
    if bins > BAND_BINS_MAX:
        raise InputError(f"band_relative_accuracy: {relative_accuracy!r} needs {bins} bins of ln(force) "
                         f"over the pilot's peaks, more than {BAND_BINS_MAX}; expected a larger accuracy")
    return log_lo, log_hi, bins


def band_grids_from_pilot(cases_path: str | os.PathLike, band_points: int,
                          band_points_normalized: int, band_bins: int,
                          mode: str = DEFAULT_MODE,
                          post_inflation: float = DEFAULT_POST_INFLATION,
                          relative_accuracy: float = DEFAULT_RELATIVE_ACCURACY) -> BandGrids:
    """Band extents from the first cases of the file (the same for any chunking).

    Time axes reach 1.5 times the longest pilot inflation of the model (its own, without
    the time factor) in the paper mode, (1 + post_inflation) times it in the continued
    mode (the end of the longest pilot history); force bins of the model alone twice
    its largest pilot peak (over the whole history, without the force factor). Values
    beyond them are counted as overflow in the bands. The factored bands' bins
    (:func:`factored_log_range`, from the pilot's ``peak_force_N``) where some case of
    the file has a model-form factor other than 1 (:func:`model_form_applies`).
    """
    n = min(case_count(cases_path), PILOT_CASES)
    pilot_cases = read_case_columns(cases_path, np.arange(n))
    reefed_stages = reefed_stage_count(pilot_cases)
    pilot = simulate_case_columns(pilot_cases, mode, post_inflation)
    ok = pilot["status"] == "inflated"
    factored = model_form_applies(cases_path)
    log_lo, log_hi, bins = factored_log_range(
        np.asarray(pilot["peak_force_N"], dtype=float)[ok], relative_accuracy)
    if not ok.any():
        return BandGrids(1.0, 1.0, 1.0, 1.0, band_points, band_points_normalized, band_bins,
                         mode, post_inflation, factored, log_lo, log_hi, bins, reefed_stages)

    def top(name):
        values = pilot[name][ok].astype(float)
        finite = values[np.isfinite(values)]
        return float(finite.max()) if finite.size and finite.max() > 0 else 1.0

    reach = 1.0 + post_inflation if mode == "continued" else 1.5
    return BandGrids(
        t_star_max=reach * top("t_inflation"), time_s_max=reach * top("inflation_time_model_s"),
        fx_max=2.0 * top("fx_peak"), force_N_max=2.0 * top("peak_force_model_N"),
        band_points=band_points, band_points_normalized=band_points_normalized,
        band_bins=band_bins, mode=mode, post_inflation=post_inflation, factored=factored,
        log_force_factored_min=log_lo, log_force_factored_max=log_hi, factored_bins=bins,
        reefed_stages=reefed_stages,
    )


def time_to_t_star(cases: Columns) -> np.ndarray:
    """t* per second of every case, V0 / R_p [1/s] (NaN for a dimensionless case)."""
    return np.asarray(cases["velocity_m_s"], dtype=float) / np.asarray(cases["rp_m"], dtype=float)


def new_chunk_counts(grids: BandGrids) -> list[np.ndarray]:
    """Zero per-block histograms of the bands of ``grids.pairs``, in that order
    (:func:`pipeline.model.band_pass.new_band_counts`)."""
    return [model_api.new_band_counts(_kernel_rows(grids, axis), len(grids.edges(qty)))
            for axis, qty in grids.pairs]


def _kernel_rows(grids: BandGrids, axis: str) -> int:
    """The rows of a band's histograms in the kernel: its grid's points, times the t / t_i
    axes for a t / t_i band (one segment each)."""
    rows = len(grids.axis(axis))
    return rows * len(grids.normalized_axes) if axis == NORMALIZED_AXIS else rows


def stored_counts(grids: BandGrids, counts: list[np.ndarray]) -> list[np.ndarray]:
    """The kernel's histograms (:func:`new_chunk_counts`, of ``grids.pairs``) as those of
    ``grids.stored_pairs``: a t / t_i band's rows cut into one band per t / t_i axis
    (views, no copy)."""
    stored = []
    for (axis, _), blocks in zip(grids.pairs, counts, strict=True):
        if axis != NORMALIZED_AXIS:
            stored.append(blocks)
            continue
        n = len(grids.axis(axis))
        stored.extend(blocks[:, k * n:(k + 1) * n] for k in range(len(grids.normalized_axes)))
    return stored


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

    The model's bands take its force alone: f_x, and f_x q0 S_p [N]. With
    ``grids.factored``, the same pass counts the force with each case's model-form
    factors (see the module notes). On the time axis [s] a case's t* is t V0 / R_p (t V0
    / (R_p T_i) for the factored force); on t / t_i, t is in units of the case's own
    t_i*, so that a case that does not inflate has no value there.
    """

    def __init__(self, cases: Columns, grids: BandGrids) -> None:
        self.cases, self.grids = cases, grids
        self.params = model_api.batch_parameters(model_columns(cases), mode=grids.mode,
                                                 post_inflation=grids.post_inflation)
        self.n_cases = self.params.shape[0]
        self.axes = [grids.axis(a) for a in ("t_star", "time_s", "t_normalized")]
        self.edges = [grids.edges("f_x"), grids.edges("force_N")]
        self.to_t_star, self.scale = time_to_t_star(cases), force_scale(cases)
        self.factors = [case_factor(cases, name, self.n_cases) for name in MODEL_FORM_INPUTS]
        self.out, self.status = model_api.new_results(self.n_cases)

    def run(self, lo: int, hi: int, counts: list[np.ndarray]) -> None:
        """Integrate cases lo..hi-1, their band values added to ``counts``
        (:func:`new_chunk_counts`)."""
        t_star, time_s, t_normalized = self.axes
        factored = None
        if self.grids.factored:
            force, time = (f[lo:hi] for f in self.factors)
            factored = model_api.FactoredBands(force, time, self.grids.edges(FACTORED_QUANTITY))
        model_api.run_kernel_bands(self.params[lo:hi], t_star, time_s, self.to_t_star[lo:hi],
                                   t_normalized, self.scale[lo:hi], *self.edges, counts,
                                   self.out[lo:hi], self.status[lo:hi], factored=factored,
                                   stage_axes=self.grids.stage_axes)

    def results(self) -> LabelledColumns:
        """The results of every case, once every block has run
        (:func:`pipeline.montecarlo.evaluate.case_result_labels`)."""
        return case_result_labels(self.cases, self.out, self.status, self.params)


def bands_from_counts(grids: BandGrids, counts: list[np.ndarray],
                      n_cases: int) -> dict[str, QuantileBands]:
    """The accumulators of ``grids.stored_pairs`` from the kernel's per-block histograms
    (:func:`new_chunk_counts`) of ``n_cases`` cases (blocks added in order; integer sums
    are exact). A factored band's edges are in ln [N]."""
    return {f"{axis}/{qty}": QuantileBands.from_counts(grids.edges(qty), blocks.sum(axis=0),
                                                       n_cases)
            for (axis, qty), blocks in zip(grids.stored_pairs, stored_counts(grids, counts),
                                           strict=True)}


def band_part(grids: BandGrids, counts: list[np.ndarray], n_cases: int) -> dict[str, np.ndarray]:
    """A chunk's bands as a bands part stores them: per band "<axis>/<quantity>" of
    ``grids.stored_pairs``, its bin ``edges`` (in ln [N] for a factored band), its histograms summed over the blocks
    (``slots``, per grid point [underflow, bins, overflow, NaN], the layout of
    :meth:`pipeline.stats.QuantileBands.from_counts`) and ``n_cases``. The slots take the
    smallest unsigned type that holds them (uint16 for a chunk of under 65,536 cases, a
    quarter of int64's bytes to write and to read back)."""
    part = {}
    for (axis, qty), blocks in zip(grids.stored_pairs, stored_counts(grids, counts), strict=True):
        slots = blocks[0] if len(blocks) == 1 else blocks.sum(axis=0)  # one block: no copy
        part[f"{axis}/{qty}/edges"] = grids.edges(qty)
        part[f"{axis}/{qty}/slots"] = slots.astype(np.min_scalar_type(int(slots.max(initial=0))))
        part[f"{axis}/{qty}/n_cases"] = np.asarray(n_cases, dtype=np.int64)
    return part


def merged_bands(bands_dir: str | os.PathLike) -> dict[str, QuantileBands]:
    """The force-history accumulators of every chunk (parts of :func:`band_part`),
    merged (exact, order independent)."""
    # per band: its edges, the running sum of the slots (int64) and of the cases; one
    # accumulator at the end (integer sums are exact: the same as merging one per part)
    sums: dict[str, list] = {}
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
            if key not in sums:
                QuantileBands.from_counts(arrays["edges"], arrays["slots"], 0)  # checks the first part's shapes
                sums[key] = [arrays["edges"], arrays["slots"].astype(np.int64), int(arrays["n_cases"])]
                continue
            edges, total, _ = sums[key]
            if (not np.array_equal(edges, arrays["edges"]) or arrays["slots"].shape != total.shape
                    or not np.issubdtype(arrays["slots"].dtype, np.integer)):
                raise InputError(f"{part}: {key}: other bin edges or grid than the first part's (rerun simulate)")
            total += arrays["slots"]
            sums[key][2] += int(arrays["n_cases"])
    return {key: QuantileBands.from_counts(edges, total, n) for key, (edges, total, n) in sums.items()}
