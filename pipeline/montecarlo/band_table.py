"""envelope.parquet's force-history bands: the percentiles of the merged histogram counts
of every grid point (:mod:`pipeline.montecarlo.bands` counts them during simulate), with
each row's accuracy and units."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import io
from pipeline.montecarlo.bands import FACTORED_QUANTITY, BandGrids, merged_bands
from pipeline.outputs.folder import BAND_AXIS_UNITS, BAND_PERCENTILES, BAND_QUANTITY_UNITS
from pipeline.stats import QuantileBands
from pipeline.stats.keys import percentile_key


def bands_frame(grids: BandGrids, accumulators: Mapping[str, QuantileBands]) -> pd.DataFrame:
    """Force-history percentile bands (envelope.parquet) from merged histogram accumulators.

    Parameters
    ----------
    grids : BandGrids
        The run's grids.
    accumulators : mapping of str to QuantileBands
        ``"<axis>/<quantity>"`` -> the accumulator of that pair of ``grids.stored_pairs``
        (a factored band's in ln [N]).

    Returns
    -------
    pandas.DataFrame
        ``axis``, ``quantity``, ``x``, ``count``, one column per ``BAND_PERCENTILES``
        (``p1`` ... ``p99_865``), ``bin_width``, ``relative_accuracy``, ``underflow``,
        ``overflow``, and the row's units: ``x_unit`` (of ``x``: "1" for t_star and
        the t / t_i axes, "s" for time_s) and ``value_unit`` (of the bands and
        ``bin_width``: "1" for f_x, "N" for force_N and force_factored_N).

    Notes
    -----
    At each grid point each percentile is read inside its histogram bin, so it is within
    one bin of the inverted-CDF sample percentile; one that falls outside the bins (or
    at a point no case reaches) is NaN, with the ``underflow`` / ``overflow`` counts of
    values below and above the bins. ``bin_width`` is the widest bin that a percentile
    of the row falls in (the uniform width of the model's bands; NaN for a factored row
    with no percentile in its bins). The factored bands (ln bins, percentiles read in ln
    and exponentiated) hold ``relative_accuracy``: each within a factor 1 + it of the
    sample percentile (NaN on the model's bands, whose bound is ``bin_width``).
    """
    rows = []
    for axis, quantity in grids.stored_pairs:
        key = f"{axis}/{quantity}"
        if key not in accumulators:
            continue
        acc = accumulators[key]
        q = acc.quantiles(list(BAND_PERCENTILES))
        logarithmic = quantity == FACTORED_QUANTITY
        frame = pd.DataFrame({"axis": axis, "quantity": quantity, "x": grids.axis(axis), "count": acc.count})
        for level, values in zip(BAND_PERCENTILES, q):
            frame[percentile_key(level)] = np.exp(values) if logarithmic else values
        if logarithmic:
            low, high = acc.bin_bounds_at(list(BAND_PERCENTILES))
            widths = np.where(np.isfinite(low), np.exp(high) - np.exp(low), -np.inf)
            widest = widths.max(axis=0)
            frame["bin_width"] = np.where(widest > -np.inf, widest, np.nan)
            frame["relative_accuracy"] = float(np.expm1(np.diff(acc.edges).max()))
        else:
            frame["bin_width"] = float(acc.edges[1] - acc.edges[0])
            frame["relative_accuracy"] = np.nan
        frame["underflow"] = acc.underflow
        frame["overflow"] = acc.overflow
        frame["x_unit"] = BAND_AXIS_UNITS[axis]
        frame["value_unit"] = BAND_QUANTITY_UNITS[quantity]
        rows.append(frame)
    return pd.concat(rows, ignore_index=True)


def band_table(out_dir: str | os.PathLike) -> pd.DataFrame:
    """Force-history percentile bands (envelope.parquet) from the simulation's histograms.

    Method: at each grid point, a histogram over all cases still inflating there (fixed
    bins: 2000 by default from zero to twice the largest model peak of the first cases;
    for the force with the model form, bins in ln(force), :mod:`pipeline.montecarlo.bands`);
    see :func:`bands_frame`.
    """
    out = Path(out_dir)
    plan = io.read_json_object(out / "results" / "_plan.json")
    return bands_frame(BandGrids(**plan["grids"]), merged_bands(out / "bands"))
