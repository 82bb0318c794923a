"""The time histories a simulation keeps: the highest-load cases and a random sample of
inflated ones, uniform in t / t_i (DIR/histories.parquet): from 0 to 1 in the paper mode,
to 1 + post_inflation in the continued mode (``phase`` 0 during the opening, 1 after full
inflation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pipeline import io
from pipeline.model import api as model_api
from pipeline.model.inputs import (
    DEFAULT_MODE,
    DEFAULT_POST_INFLATION,
    HISTORY_COLUMNS,
    PAPER_X0,
)
from pipeline.montecarlo.evaluate import model_columns
from pipeline.montecarlo.store import read_case_columns
from pipeline.physics.dimensional import force_scale

#: Columns of histories.parquet, with units.
HISTORY_UNITS = {"case_id": "1", "selection": "", "t": "1", "time_s": "s", "t_normalized": "1",
                 "x_f": "1", "dxf_dt": "1", "r_c": "1", "drc_dt": "1", "gamma_rad": "rad",
                 "f_x": "1", "phase": "1", "force_N": "N", "x0": "1", "rp_m": "m",
                 "velocity_m_s": "m/s"}


def select_histories(out: Path, n_highest: int, n_random: int, seed: int,
                     n_points: int, mode: str = DEFAULT_MODE,
                     post_inflation: float = DEFAULT_POST_INFLATION) -> pd.DataFrame:
    """Histories of the ``n_highest`` highest-load and of ``n_random`` randomly chosen
    inflated cases of the finished results in ``out``, written to out/histories.parquet.

    The random sample is drawn from ``seed`` (the experiment's, in a stream of its own),
    among the inflated cases, and does not depend on chunking. Memory: only the case ids
    and loads of the inflated cases are kept while the parts are scanned. ``mode`` and
    ``post_inflation`` are the model's, as in the results.
    """
    ids, highest = _inflated_and_highest(out / "results", n_highest)
    rng = np.random.default_rng([seed, 0x5EED])
    pool = ids[~np.isin(ids, highest)]  # setdiff1d of ascending, unique ids, without a sort
    random_ids = np.sort(rng.choice(pool, size=min(n_random, len(pool)), replace=False)) \
        if len(pool) else np.empty(0, dtype=np.int64)
    chosen = np.concatenate([highest, random_ids]).astype(np.int64)
    selection = ["highest_load"] * len(highest) + ["random"] * len(random_ids)
    frame = history_table(out / "cases.parquet", chosen, selection, n_points, mode,
                          post_inflation)
    io.write_parquet(out / "histories.parquet", frame, units=HISTORY_UNITS)
    return frame


def _inflated_and_highest(results_dir: Path, n_highest: int) -> tuple[np.ndarray, np.ndarray]:
    """The case ids of the inflated cases, in case order, and of the ``n_highest`` with
    the highest load, highest first (ties: the earlier case). A part whose inflated
    cases have no force in newtons (a dimensionless experiment) ranks by f_x0 instead."""
    ids, loads = [], []
    for part in sorted(results_dir.glob("part-*.parquet")):
        table = pq.read_table(part, columns=["case_id", "status", "peak_force_N", "fx_max"])
        ok = table.filter(pc.equal(table.column("status"), "inflated"))
        force = ok.column("peak_force_N").to_numpy()
        load = force if np.isfinite(force).any() else ok.column("fx_max").to_numpy()
        ids.append(ok.column("case_id").to_numpy())
        loads.append(load)
    if not ids:
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
    ids_all = np.concatenate(ids).astype(np.int64)
    load_all = np.concatenate(loads).astype(float)
    ranked = np.flatnonzero(~np.isnan(load_all))
    if ranked.size > n_highest > 0:
        threshold = np.partition(load_all[ranked], ranked.size - n_highest)[ranked.size - n_highest]
        ranked = ranked[load_all[ranked] >= threshold]
    order = np.lexsort((ranked, -load_all[ranked]))  # highest first, ties in case order
    return ids_all, ids_all[ranked[order][:max(n_highest, 0)]]


def history_table(cases_path: Path, case_ids: np.ndarray, selection: list[str],
                  n_points: int, mode: str = DEFAULT_MODE,
                  post_inflation: float = DEFAULT_POST_INFLATION) -> pd.DataFrame:
    """Long table of histories, uniform in t / t_i from 0 to 1 (paper mode) or to
    1 + post_inflation (continued mode), for the given cases."""
    columns = list(HISTORY_UNITS)
    if len(case_ids) == 0:
        return pd.DataFrame({c: pd.Series(dtype=float) for c in columns})
    cases = read_case_columns(cases_path, case_ids)
    end = 1.0 + post_inflation if mode == "continued" else 1.0
    results, hist = model_api.inflate_batch_history(
        pd.DataFrame(model_columns(cases)), np.linspace(0.0, end, n_points),
        normalized=True, mode=mode, post_inflation=post_inflation)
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
        "t_normalized": t / results["t_inflation"].to_numpy()[case_of_row],
        "force_N": table["f_x"] * force_scale(cases)[case_of_row],
        "x0": x0[case_of_row], "rp_m": rp, "velocity_m_s": v0,
    })
    return pd.DataFrame({name: table[name] for name in columns})
