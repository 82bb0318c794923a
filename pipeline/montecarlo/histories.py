"""The time histories a simulation keeps: the highest-load cases and a random sample of
inflated ones, uniform in t / t_i (DIR/histories.parquet): from 0 to 1 in the paper mode,
to 1 + post_inflation in the continued mode (``phase`` 0 during the opening, 1 after full
inflation)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pipeline import io
from pipeline.model import api as model_api
from pipeline.model.inputs import (
    DEFAULT_MODE,
    DEFAULT_POST_INFLATION,
    HISTORY_COLUMNS,
    PAPER_X0,
    RESULT_COLUMNS,
)
from pipeline.montecarlo.evaluate import model_columns
from pipeline.montecarlo.store import read_case_columns
from pipeline.physics.dimensional import force_scale

#: Columns of histories.parquet, with units.
HISTORY_UNITS = {"case_id": "1", "selection": "", "t": "1", "time_s": "s", "t_normalized": "1",
                 "x_f": "1", "dxf_dt": "1", "r_c": "1", "drc_dt": "1", "gamma_rad": "rad",
                 "f_x": "1", "phase": "1", "stage": "1", "force_N": "N", "x0": "1", "rp_m": "m",
                 "velocity_m_s": "m/s"}


@dataclass(frozen=True)
class ChunkSummary:
    """What the end of a simulation needs of a chunk's results, so that it does not read
    them again: the chunk's status counts, which of its cases inflated, and its
    candidates for the highest loads.

    Attributes
    ----------
    start : case_id of the chunk's first case.
    n_cases : cases of the chunk.
    status_counts : cases by status, names in sorted order.
    inflated : whether each case inflated, packed 8 to a byte (``np.packbits``).
    highest_ids, highest_loads : the chunk's ``n_highest`` inflated cases of highest load
        (:func:`highest_loads`), highest first, and their loads (peak_force_N [N], or
        f_x0 [-] where the chunk has no force in newtons).
    """

    start: int
    n_cases: int
    status_counts: dict[str, int]
    inflated: np.ndarray
    highest_ids: np.ndarray
    highest_loads: np.ndarray

    def inflated_ids(self) -> np.ndarray:
        """case_id of every inflated case, ascending."""
        bits = np.unpackbits(self.inflated, count=self.n_cases).astype(bool)
        return self.start + np.flatnonzero(bits)


def summarise_chunk(start: int, status_counts: dict[str, int], inflated: np.ndarray,
                    peak_force_N: np.ndarray, fx_max: np.ndarray, n_highest: int) -> ChunkSummary:
    """The :class:`ChunkSummary` of the chunk of cases start, start + 1, ...: their status
    counts, whether each inflated (bool), their peak_force_N [N] and fx_max [-]. The
    inflated cases rank by peak_force_N, or by fx_max where none of them has a force in
    newtons (a dimensionless experiment)."""
    inflated = np.asarray(inflated, dtype=bool)
    ids = start + np.flatnonzero(inflated)
    force = np.asarray(peak_force_N, dtype=float)[inflated]
    loads = force if np.isfinite(force).any() else np.asarray(fx_max, dtype=float)[inflated]
    chosen = highest_loads(ids, loads, n_highest)
    return ChunkSummary(int(start), int(inflated.size), dict(status_counts), np.packbits(inflated),
                        ids[chosen], loads[chosen])


def read_chunk_summary(part: Path, start: int, n_highest: int) -> ChunkSummary:
    """The :class:`ChunkSummary` of a results part written before (a resumed run)."""
    # ParquetFile, not read_table: that goes through pyarrow.dataset, which imports pandas
    table = pq.ParquetFile(part).read(columns=["status", "peak_force_N", "fx_max"])
    status = table.column("status")
    found = pc.value_counts(status)
    counts = {str(name): int(count) for name, count in
              sorted(zip(found.field("values").to_pylist(), found.field("counts").to_pylist()))}
    inflated_text = io.text_array(["inflated"], np.zeros(1, dtype=np.intp))[0]  # pa.scalar imports pandas
    inflated = io.column_values(pc.equal(status, inflated_text))
    return summarise_chunk(start, counts, inflated, io.column_values(table.column("peak_force_N")),
                           io.column_values(table.column("fx_max")), n_highest)


def highest_loads(ids: np.ndarray, loads: np.ndarray, n: int) -> np.ndarray:
    """Positions of the ``n`` highest loads (NaN left out), highest first, ties by the
    lower case_id in ``ids``. Applied to the candidates of every chunk, it gives the
    overall highest: each of those is among its own chunk's highest."""
    ranked = np.flatnonzero(~np.isnan(loads))
    if ranked.size > n > 0:
        threshold = np.partition(loads[ranked], ranked.size - n)[ranked.size - n]
        ranked = ranked[loads[ranked] >= threshold]
    order = np.lexsort((ids[ranked], -loads[ranked]))
    return ranked[order][:max(n, 0)]


def select_histories(out: Path, summaries: list[ChunkSummary], n_highest: int, n_random: int,
                     seed: int, n_points: int, mode: str = DEFAULT_MODE,
                     post_inflation: float = DEFAULT_POST_INFLATION) -> dict[str, np.ndarray]:
    """Histories of the ``n_highest`` highest-load and of ``n_random`` randomly chosen
    inflated cases of the finished results in ``out`` (the :class:`ChunkSummary` of every
    chunk, in case order), written to out/histories.parquet.

    The random sample is drawn from ``seed`` (the experiment's, in a stream of its own),
    among the inflated cases, and does not depend on chunking. ``mode`` and
    ``post_inflation`` are the model's, as in the results.
    """
    none = [np.empty(0, dtype=np.int64)]
    ids = np.concatenate(none + [s.inflated_ids() for s in summaries])
    candidates = np.concatenate(none + [s.highest_ids for s in summaries])
    loads = np.concatenate([np.empty(0)] + [s.highest_loads for s in summaries])
    highest = candidates[highest_loads(candidates, loads, n_highest)]
    rng = np.random.default_rng([seed, 0x5EED])
    pool = ids[~np.isin(ids, highest)]  # setdiff1d of ascending, unique ids, without a sort
    random_ids = np.sort(rng.choice(pool, size=min(n_random, len(pool)), replace=False)) \
        if len(pool) else np.empty(0, dtype=np.int64)
    chosen = np.concatenate([highest, random_ids]).astype(np.int64)
    selection = ["highest_load"] * len(highest) + ["random"] * len(random_ids)
    table = history_table(out / "cases.parquet", chosen, selection, n_points, mode,
                          post_inflation)
    io.write_parquet(out / "histories.parquet", io.arrow_table(table), units=HISTORY_UNITS)
    return table


def history_table(cases_path: Path, case_ids: np.ndarray, selection: list[str],
                  n_points: int, mode: str = DEFAULT_MODE,
                  post_inflation: float = DEFAULT_POST_INFLATION) -> dict[str, np.ndarray]:
    """Long table of histories, uniform in t / t_i from 0 to 1 (paper mode) or to
    1 + post_inflation (continued mode), for the given cases: the columns of
    :data:`HISTORY_UNITS`, in order, one array each."""
    columns = list(HISTORY_UNITS)
    if len(case_ids) == 0:
        empty = {"case_id": np.empty(0, dtype=np.int64), "selection": np.empty(0, dtype=object)}
        return {c: empty.get(c, np.empty(0)) for c in columns}
    cases = read_case_columns(cases_path, case_ids)
    end = 1.0 + post_inflation if mode == "continued" else 1.0
    params = model_api.batch_parameters(model_columns(cases), mode=mode,
                                        post_inflation=post_inflation)
    out, _, hist = model_api.run_kernel_history(params, np.linspace(0.0, end, n_points),
                                                     normalized=True)
    t_inflation = out[:, list(RESULT_COLUMNS).index("t_inflation")]
    case_of_row, point = np.nonzero(np.isfinite(hist[:, :, HISTORY_COLUMNS.index("t")]))
    rows = hist[case_of_row, point]
    table = {name: rows[:, j] for j, name in enumerate(HISTORY_COLUMNS)}
    t = table["t"]
    rp = np.asarray(cases["rp_m"], dtype=float)[case_of_row]
    v0 = np.asarray(cases["velocity_m_s"], dtype=float)[case_of_row]
    x0 = np.asarray(cases["x0"], dtype=float) if "x0" in cases else np.full(len(case_ids), PAPER_X0)
    table.update({
        "case_id": np.asarray(case_ids, dtype=np.int64)[case_of_row],
        "selection": np.asarray(selection, dtype=object)[case_of_row],
        "time_s": t * rp / v0,
        "t_normalized": t / t_inflation[case_of_row],
        "force_N": table["f_x"] * force_scale(cases)[case_of_row],
        "x0": x0[case_of_row], "rp_m": rp, "velocity_m_s": v0,
    })
    return {name: table[name] for name in columns}
