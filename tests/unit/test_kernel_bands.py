"""The kernel's single pass with band grids: the same results as inflate_batch, the same
force on the band grids as the recorded histories (inflate_batch_history), and histogram
counts equal to QuantileBands.add on those values, whatever the thread count, block
count or kept-steps buffer."""

import numba
import numpy as np
import pandas as pd
import pytest

from pipeline.errors import InputError
from pipeline.model import api, inflate_batch, inflate_batch_bands, inflate_batch_history
from pipeline.model import kernel as k
from pipeline.model.inputs import HISTORY_COLUMNS
from pipeline.montecarlo.evaluate import model_frame  # the case tables carry SI columns too
from pipeline.stats.quantile_bands import QuantileBands

FX = HISTORY_COLUMNS.index("f_x")


def _cases(n: int, seed: int = 0) -> pd.DataFrame:
    """Dispersed disk-gap-band-like cases (gravity on, a quarter in a wind tunnel)."""
    rng = np.random.default_rng(seed)
    k_p = 10 ** rng.uniform(-0.5, 1.5, n)
    k_t = np.where(rng.random(n) < 0.25, np.inf, k_p * 10 ** rng.uniform(0.3, 1.2, n))
    c_d = rng.normal(1.1, 0.1, n)
    return pd.DataFrame({
        "k_t": k_t, "k_p": k_p, "c_d": c_d, "c_r": c_d * rng.uniform(0.72, 0.85, n),
        "b_x": rng.uniform(0.25, 1.0, n), "b_r": rng.uniform(0.5, 2.0, n),
        "r0": rng.uniform(0.2, 0.3, n), "froude": rng.uniform(30.0, 120.0, n),
        "gamma0": rng.uniform(0.0, 0.5, n),
    })


def _setup(n: int, mode: str):
    cases = _cases(n)
    t_i = inflate_batch(cases, mode="paper")["t_inflation"].to_numpy()
    rng = np.random.default_rng(1)
    time_to_t_star = rng.uniform(20.0, 60.0, n)  # V0 / R_p [1/s]
    force_scale = rng.uniform(1e3, 5e4, n)  # q0 S_p [N]
    reach = 2.0 if mode == "continued" else 1.5
    axes = (np.linspace(0.0, reach * np.nanmax(t_i), 41),
            np.linspace(0.0, reach * np.nanmax(t_i) / 40.0, 37),
            np.linspace(0.0, 2.0 if mode == "continued" else 1.0, 21))
    fx_top = 1.5 * inflate_batch(cases, mode=mode)["fx_peak"].max()
    edges = (np.linspace(0.0, fx_top, 301), np.linspace(0.0, fx_top * force_scale.mean(), 257))
    return cases, time_to_t_star, force_scale, axes, edges


def _zero_counts(axes, edges, blocks=None):
    pairs = [(axes[0], edges[0]), (axes[1], edges[1]), (axes[2], edges[0]), (axes[2], edges[1])]
    if blocks is None:
        return [api.new_band_counts(a.size, e.size) for a, e in pairs]
    return [np.zeros((blocks, a.size, e.size + 2), dtype=np.int64) for a, e in pairs]


def _reference_counts(cases, time_to_t_star, force_scale, axes, edges, mode):
    """The bands from the recorded histories, counted by QuantileBands.add."""
    n = len(cases)
    _, star = inflate_batch_history(cases, axes[0], mode=mode)
    _, time = inflate_batch_history(cases, axes[1][None, :] * time_to_t_star[:, None], mode=mode)
    _, norm = inflate_batch_history(cases, axes[2], normalized=True, mode=mode)
    values = [star[:, :, FX], time[:, :, FX] * force_scale[:, None], norm[:, :, FX],
              norm[:, :, FX] * force_scale[:, None]]
    bands = [QuantileBands(e, v.shape[1]).add(v)
             for v, e in zip(values, [edges[0], edges[1], edges[0], edges[1]], strict=True)]
    assert all(b.n_cases == n for b in bands)
    return bands


def _as_bands(counts, edges, n):
    return [QuantileBands.from_counts(e, c.sum(axis=0), n)
            for c, e in zip(counts, [edges[0], edges[1], edges[0], edges[1]], strict=True)]


def _same(a: QuantileBands, b: QuantileBands) -> None:
    for name, value in a.to_arrays().items():
        np.testing.assert_array_equal(value, b.to_arrays()[name], err_msg=name)


def test_compiled_counts_equal_quantile_bands_add():
    rng = np.random.default_rng(3)
    for edges in (np.linspace(-1.0, 3.0, 81), np.geomspace(0.01, 10.0, 57)):
        values = rng.uniform(edges[0] - 0.5, edges[-1] + 0.5, (3000, 17))
        # the edges themselves, both ends, infinities and NaN
        values[:40, :] = rng.choice(edges, (40, 17))
        values[40:60, :] = edges[-1]
        values[60:80, :] = edges[0]
        values[80:90, ::2] = np.nan
        values[90:95, 1::3] = np.inf
        values[95:100, 2::3] = -np.inf
        values[100:110, :] = np.nextafter(edges[-1], np.inf)
        values[110:120, :] = np.nextafter(edges[0], -np.inf)
        counts = np.zeros((17, edges.size + 2), dtype=np.int64)
        k.histogram_counts(values, edges, counts)
        _same(QuantileBands.from_counts(edges, counts, len(values)),
              QuantileBands(edges, 17).add(values))


def test_compiled_slots_are_searchsorted_on_and_next_to_every_edge():
    """The compiled slot (a guess from uniform spacing, corrected against the edges)
    against ``np.searchsorted(edges, x, side="right")`` (edges[-1] in the last bin, NaN in
    the last slot) on the edges, their neighbouring floats and points a fraction of a bin
    either side, for uniform edges and others."""
    for edges in (np.linspace(0.0, 2.4e5, 2001), np.linspace(-1.3, 7.7, 401),
                  np.geomspace(1e-3, 1e3, 301), np.linspace(0.0, 1.0, 11) ** 2):
        width = np.diff(edges).min()
        values = np.concatenate([edges, np.nextafter(edges, np.inf), np.nextafter(edges, -np.inf),
                                 edges + 1e-7 * width, edges - 1e-7 * width, edges + 1e-5 * width,
                                 edges - 3e-6 * width, edges + 0.5 * width,
                                 [np.nan, np.inf, -np.inf, 0.0, -0.0, 1e308, -1e308]])
        expected = np.searchsorted(edges, values, side="right")
        expected[values == edges[-1]] = edges.size - 1
        expected[np.isnan(values)] = edges.size + 1
        counts = np.zeros((values.size, edges.size + 2), dtype=np.int64)
        k.histogram_counts(values[None, :], edges, counts)
        np.testing.assert_array_equal(counts.argmax(axis=1), expected)
        assert counts.sum() == values.size


def test_from_counts_refuses_a_wrong_layout():
    edges = np.linspace(0.0, 1.0, 11)
    with pytest.raises(InputError, match="counts"):
        QuantileBands.from_counts(edges, np.zeros((4, 12), dtype=np.int64), 0)
    with pytest.raises(InputError, match="counts"):
        QuantileBands.from_counts(edges, np.zeros((4, 13)), 0)


@pytest.mark.parametrize("mode", ["paper", "continued"])
def test_one_pass_gives_the_results_and_bands_of_the_recorded_histories(mode):
    cases, time_to_t_star, force_scale, axes, edges = _setup(300, mode)
    counts = _zero_counts(axes, edges)
    results = inflate_batch_bands(cases, axes[0], axes[1], time_to_t_star, axes[2],
                                  force_scale, *edges, counts, mode=mode)
    pd.testing.assert_frame_equal(results, inflate_batch(cases, mode=mode), check_exact=True)
    reference = _reference_counts(cases, time_to_t_star, force_scale, axes, edges, mode)
    for got, want in zip(_as_bands(counts, edges, len(cases)), reference, strict=True):
        _same(got, want)
    # the bands see the histories: not all NaN, and in the continued mode the held phase
    star = _as_bands(counts, edges, len(cases))[0]
    assert star.count.max() == len(cases)
    if mode == "continued":
        assert (_as_bands(counts, edges, len(cases))[2].count[-5:] > 0).all()


def test_counts_do_not_depend_on_threads_blocks_or_the_steps_buffer():
    cases, time_to_t_star, force_scale, axes, edges = _setup(200, "continued")
    params = api.batch_parameters(cases, mode="continued")
    runs = []
    before = numba.get_num_threads()
    try:
        for threads, blocks, capacity in [(1, 1, k.STEPS_CAPACITY), (2, 2, 1), (2, 7, 3),
                                          (1, 3, 16)]:
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            counts = _zero_counts(axes, edges, blocks)
            out = np.empty((len(cases), k.N_OUT))
            status = np.empty(len(cases), dtype=np.int64)
            api.run_kernel_bands(params, *axes[:2], time_to_t_star, axes[2], force_scale,
                                 *edges, counts, out=out, status=status,
                                 steps_capacity=capacity)
            runs.append((out, status, [c.sum(axis=0) for c in counts]))
    finally:
        numba.set_num_threads(before)
    out0, status0, counts0 = runs[0]
    for out, status, counts in runs[1:]:
        assert out.tobytes() == out0.tobytes()
        np.testing.assert_array_equal(status, status0)
        for a, b in zip(counts, counts0, strict=True):
            np.testing.assert_array_equal(a, b)


def test_a_block_of_more_cases_than_its_near_counts_hold_counts_every_one():
    """One block of 70,000 cases, more than the kernel's uint16 histograms hold between two
    flushes (NEAR_COUNT_CASES) and many times its pending rows (PENDING_CASES): 69,800
    cases of invalid inputs (ended at once: every grid point in the NaN slot), then 200
    dispersed ones. The counts are the 200 cases' counted alone plus 69,800 in every
    row's NaN slot; a histogram that wrapped at 2^16 would hold 65,536 fewer there."""
    cases, time_to_t_star, force_scale, axes, edges = _setup(200, "continued")
    params = api.batch_parameters(cases, mode="continued")
    n_invalid = 69_800
    assert n_invalid + len(cases) > k.NEAR_COUNT_CASES > 2 ** 15 and n_invalid > 10 * k.PENDING_CASES
    invalid = np.repeat(params[:1], n_invalid, axis=0)
    invalid[:, k.P_R0] = 2.0  # r0 outside (0, 1): invalid inputs
    all_params = np.concatenate([invalid, params])
    scales = [np.concatenate([np.ones(n_invalid), a]) for a in (time_to_t_star, force_scale)]

    def counted(p, time_scale, force):
        counts = _zero_counts(axes, edges, blocks=1)
        _, status = api.run_kernel_bands(p, *axes[:2], time_scale, axes[2], force, *edges, counts)
        return status, counts

    status, counts = counted(all_params, *scales)
    alone_status, alone = counted(params, time_to_t_star, force_scale)
    assert (status[:n_invalid] == k.ST_INVALID_INPUT).all()
    np.testing.assert_array_equal(status[n_invalid:], alone_status)
    for got, want in zip(counts, alone, strict=True):
        want = want.copy()
        want[..., -1] += n_invalid
        np.testing.assert_array_equal(got, want)
        assert (got.sum(axis=-1) == n_invalid + len(cases)).all()


def test_a_full_steps_buffer_is_reported_not_lost():
    cases = _cases(1)
    p = api.batch_parameters(cases, mode="paper")[0]
    norm = np.linspace(0.0, 1.0, 11)
    no_axis = np.empty(0)

    def run(rows):
        work = k.new_work()
        values = np.empty(norm.size)
        out = np.empty(k.N_OUT)
        k.integrate_on_grids(p, no_axis, out, np.empty((0, k.N_HIST)), work,
                             k.CaseBands((no_axis, no_axis, no_axis, norm), np.ones(k.N_CASE_SCALES),
                                         (no_axis, no_axis, no_axis, values),
                                         np.empty((rows, k.STEP_ROWS, k.N_STATE))))
        return work[k.BAND_CURSOR, k.C_KEPT], values, out

    kept, values, out = run(4096)
    assert kept == out[k.O_N_STEPS] and np.isfinite(values).all()
    kept, short, _ = run(3)
    assert kept == k.STEPS_OVERFLOW and np.isnan(short).all()


def test_model_form_factors_leave_the_bands_alone():
    from pipeline.montecarlo.bands import BandGrids, bands_from_counts, new_chunk_counts, simulate_with_bands

    cases = _cases(60)
    cases["case_id"] = np.arange(len(cases))
    cases["rp_m"] = 4.0
    cases["velocity_m_s"] = 500.0
    cases["dynamic_pressure_Pa"] = 300.0
    cases["sp_m2"] = np.pi * 16.0
    grids = BandGrids(t_star_max=60.0, time_s_max=0.5, fx_max=4.0, force_N_max=6e4,
                      band_points=31, band_points_normalized=21, band_bins=100)
    arrays = []
    for factor in (1.0, 1.3):
        frame = cases.assign(model_form_force_factor=factor, model_form_time_factor=factor)
        counts = new_chunk_counts(grids)
        results = simulate_with_bands(frame, grids, counts)
        np.testing.assert_allclose(results["peak_force_N"], results["peak_force_model_N"] * factor)
        arrays.append({key: band.to_arrays() for key, band in
                       bands_from_counts(grids, counts, len(frame)).items()})
    for key in arrays[0]:
        for name in arrays[0][key]:
            np.testing.assert_array_equal(arrays[0][key][name], arrays[1][key][name])


# -- the force with each case's model-form factors -------------------------------------


def _factors(n: int, df: float, sigma_log: float, seed: int = 5):
    """Log-Student-t force and time factors (the model form's law), independent."""
    rng = np.random.default_rng(seed)
    return (np.exp(sigma_log * rng.standard_t(df, n)), np.exp(0.5 * sigma_log * rng.standard_t(df, n)))


def _dimensional_cases(n: int, force_factor, time_factor) -> pd.DataFrame:
    cases = _cases(n)
    rng = np.random.default_rng(2)
    cases["case_id"] = np.arange(n)
    cases["rp_m"] = rng.uniform(3.0, 6.0, n)
    cases["velocity_m_s"] = rng.uniform(60.0, 500.0, n)
    cases["dynamic_pressure_Pa"] = rng.uniform(200.0, 3000.0, n)
    cases["sp_m2"] = np.pi * cases["rp_m"] ** 2
    cases["model_form_force_factor"] = force_factor
    cases["model_form_time_factor"] = time_factor
    return cases


def _factored_histories(cases: pd.DataFrame, grids, mode: str):
    """The factored force F_i f(t / T_i) q0 S_p [N] of every case on the band grids, from
    the recorded histories (inflate_batch_history), independently of the band pass."""
    to_t_star = (cases["velocity_m_s"] / cases["rp_m"]).to_numpy()
    force, time = cases["model_form_force_factor"].to_numpy(), cases["model_form_time_factor"].to_numpy()
    scale = (cases["dynamic_pressure_Pa"] * cases["sp_m2"]).to_numpy() * force
    settings = {"mode": mode, "post_inflation": grids.post_inflation}
    _, over_time = inflate_batch_history(model_frame(cases), grids.axis("time_s")[None, :] * (to_t_star / time)[:, None],
                                         **settings)
    _, over_norm = inflate_batch_history(model_frame(cases), grids.axis("t_normalized"), normalized=True, **settings)
    return {"time_s": over_time[:, :, FX] * scale[:, None],
            "t_normalized": over_norm[:, :, FX] * scale[:, None]}


def _grids(cases: pd.DataFrame, mode: str, relative_accuracy: float):
    from pipeline.montecarlo.bands import BandGrids, factored_log_range

    results = inflate_batch(model_frame(cases), mode=mode)
    ok = (results["status"] == "inflated").to_numpy()
    to_s = (cases["rp_m"] / cases["velocity_m_s"]).to_numpy()
    peak_model = results["fx_peak"].to_numpy() * (cases["dynamic_pressure_Pa"] * cases["sp_m2"]).to_numpy()
    log_lo, log_hi, bins = factored_log_range((peak_model * cases["model_form_force_factor"].to_numpy())[ok],
                                              relative_accuracy)
    reach = 2.0 if mode == "continued" else 1.5
    return BandGrids(t_star_max=reach * np.nanmax(results["t_inflation"][ok]),
                     time_s_max=reach * np.nanmax((results["t_inflation"] * to_s)[ok]),
                     fx_max=2.0 * results["fx_peak"][ok].max(), force_N_max=2.0 * peak_model[ok].max(),
                     band_points=31, band_points_normalized=21, band_bins=300, mode=mode,
                     post_inflation=1.0, factored=True, log_force_factored_min=log_lo,
                     log_force_factored_max=log_hi, factored_bins=bins)


@pytest.mark.parametrize("df, sigma_log", [(9.0, 0.15), (2.0, 0.3)])
def test_factored_bands_hold_their_relative_accuracy_against_np_quantile(df, sigma_log):
    """The factored bands (one pass, ln bins) against numpy's inverted-CDF percentiles of
    the factored histories computed directly: each drawn band within a factor 1 + r of
    it; a percentile outside the binned range NaN, never an edge; for a default-like
    factor (df 9) and a heavy-tailed one (df 2, sigma_log 0.3)."""
    from pipeline.montecarlo.bands import bands_from_counts, new_chunk_counts, simulate_with_bands
    from pipeline.montecarlo.band_table import bands_frame
    from pipeline.outputs.folder import BAND_PERCENTILES
    from pipeline.stats.keys import percentile_key

    n, accuracy, mode = 1500, 0.005, "continued"
    cases = _dimensional_cases(n, *_factors(n, df, sigma_log))
    grids = _grids(cases, mode, accuracy)
    counts = new_chunk_counts(grids)
    simulate_with_bands(cases, grids, counts)
    frame = bands_frame(grids, bands_from_counts(grids, counts, n))
    direct = _factored_histories(cases, grids, mode)
    lo, hi = np.exp(grids.log_force_factored_min), np.exp(grids.log_force_factored_max)
    checked = 0
    for axis, values in direct.items():
        rows = frame[(frame["axis"] == axis) & (frame["quantity"] == "force_factored_N")]
        assert len(rows) == values.shape[1]
        np.testing.assert_array_equal(rows["count"], np.isfinite(values).sum(axis=0))
        assert rows["relative_accuracy"].max() <= accuracy
        counted = np.isfinite(values).any(axis=0)
        for q in BAND_PERCENTILES:
            band = rows[percentile_key(q)].to_numpy()
            exact = np.full(values.shape[1], np.nan)
            exact[counted] = np.nanquantile(values[:, counted], q / 100, axis=0, method="inverted_cdf")
            inside = (exact >= lo) & (exact <= hi)
            assert np.isnan(band[~inside]).all()  # outside the bins: NaN, not an edge
            ratio = band[inside] / exact[inside]
            assert np.all(np.abs(ratio - 1.0) <= accuracy * (1 + 1e-9)), (axis, q, ratio.min(), ratio.max())
            checked += int(inside.sum())
    assert checked > 0.8 * len(BAND_PERCENTILES) * sum(v.shape[1] for v in direct.values())
    # the model's own bands of the same pass: without the factors
    model = _factored_histories(cases.assign(model_form_force_factor=1.0, model_form_time_factor=1.0),
                                grids, mode)["time_s"]
    rows = frame[(frame["axis"] == "time_s") & (frame["quantity"] == "force_N")]
    exact = np.nanquantile(model[:, 1:], 0.5, axis=0, method="inverted_cdf")
    width = grids.force_N_max / grids.band_bins
    assert np.all(np.abs(rows["p50"].to_numpy()[1:] - exact) <= width * (1 + 1e-9))


def test_heavy_tailed_factored_bands_count_the_tail_above_the_range():
    """A percentile above the binned range is NaN with the overflow counted, never the
    top edge: bins sized on a pilot of factors near 1, then a case set with a heavy tail."""
    from pipeline.montecarlo.bands import bands_from_counts, new_chunk_counts, simulate_with_bands
    from pipeline.montecarlo.band_table import bands_frame
    from dataclasses import replace

    n = 400
    cases = _dimensional_cases(n, *_factors(n, 2.0, 0.3))
    grids = _grids(cases.assign(model_form_force_factor=1.0), "paper", 0.01)
    grids = replace(grids, post_inflation=0.0)
    forced = cases.assign(model_form_force_factor=np.where(np.arange(n) % 4 == 0, 1e6, 1.0))
    counts = new_chunk_counts(grids)
    simulate_with_bands(forced, grids, counts)
    rows = bands_frame(grids, bands_from_counts(grids, counts, n))
    rows = rows[(rows["axis"] == "t_normalized") & (rows["quantity"] == "force_factored_N")]
    above = rows["overflow"].to_numpy() > 0.2 * rows["count"].to_numpy()
    assert above[1:].all()
    assert np.isnan(rows["p99"].to_numpy()[above]).all()
    assert np.isfinite(rows["p50"].to_numpy()[1:]).all()
    assert (rows["p50"].to_numpy() <= np.exp(grids.log_force_factored_max)).all()


def test_factored_counts_equal_quantile_bands_of_the_recorded_histories_on_any_threads():
    """The factored histograms of the one pass, exactly the counts of QuantileBands.add on
    ln of the directly computed factored histories, whatever the threads, blocks or
    steps buffer."""
    n, mode = 200, "continued"
    cases = _dimensional_cases(n, *_factors(n, 2.0, 0.3))
    grids = _grids(cases, mode, 0.01)
    direct = _factored_histories(cases, grids, mode)
    log_edges = grids.edges("force_factored_N")
    with np.errstate(divide="ignore", invalid="ignore"):
        reference = [QuantileBands(log_edges, v.shape[1]).add(np.where(v > 0, np.log(v), np.where(v <= 0, -np.inf, v)))
                     for v in (direct["time_s"], direct["t_normalized"])]
    params = api.batch_parameters(model_frame(cases), mode=mode, post_inflation=1.0)
    axes = [grids.axis(a) for a in ("t_star", "time_s", "t_normalized")]
    edges = [grids.edges("f_x"), grids.edges("force_N")]
    to_t_star = (cases["velocity_m_s"] / cases["rp_m"]).to_numpy()
    scale = (cases["dynamic_pressure_Pa"] * cases["sp_m2"]).to_numpy()
    factored = api.FactoredBands(cases["model_form_force_factor"].to_numpy(),
                                 cases["model_form_time_factor"].to_numpy(), log_edges)
    runs = []
    before = numba.get_num_threads()
    try:
        for threads, blocks, capacity in [(1, 1, k.STEPS_CAPACITY), (2, 5, 2), (2, 2, 1)]:
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            sizes = [(axes[0], edges[0]), (axes[1], edges[1]), (axes[2], edges[0]), (axes[2], edges[1]),
                     (axes[1], log_edges), (axes[2], log_edges)]
            counts = [np.zeros((blocks, a.size, e.size + 2), dtype=np.int64) for a, e in sizes]
            out, status = api.run_kernel_bands(params, axes[0], axes[1], to_t_star, axes[2], scale, *edges,
                                               counts, factored=factored, steps_capacity=capacity)
            runs.append((out, status, [c.sum(axis=0) for c in counts]))
    finally:
        numba.set_num_threads(before)
    out0, status0, counts0 = runs[0]
    for got, want in zip(counts0[4:], reference, strict=True):
        _same(QuantileBands.from_counts(log_edges, got, n), want)
    # the model's bands of the same pass are those of a pass without the factored ones
    alone = [np.zeros((1, a.size, e.size + 2), dtype=np.int64) for a, e in sizes[:4]]
    out_alone, _ = api.run_kernel_bands(params, axes[0], axes[1], to_t_star, axes[2], scale, *edges, alone)
    assert out_alone.tobytes() == out0.tobytes()
    for a, b in zip(alone, counts0[:4], strict=True):
        np.testing.assert_array_equal(a[0], b)
    for out, status, counts in runs[1:]:
        assert out.tobytes() == out0.tobytes()
        np.testing.assert_array_equal(status, status0)
        for a, b in zip(counts, counts0, strict=True):
            np.testing.assert_array_equal(a, b)


def test_model_bands_are_sized_from_the_models_own_peak_not_the_factored_load(tmp_path):
    """band_grids_from_pilot: the model's force bins reach twice the model's largest pilot
    peak (fx_peak q0 S_p, from inflate_batch) and its time axis the model's inflation
    time, whatever the factors; the factored bands exist only where a factor is not 1."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from pipeline.montecarlo.bands import FACTORED_LOW_FRACTION, band_grids_from_pilot

    n = 300
    grids = {}
    for name, force, time in [("one", 1.0, 1.0), ("three", 3.0, 2.0)]:
        cases = _dimensional_cases(n, force, time)
        path = tmp_path / f"{name}.parquet"
        pq.write_table(pa.Table.from_pandas(cases, preserve_index=False), path)
        grids[name] = band_grids_from_pilot(path, 11, 11, 100, mode="continued", post_inflation=1.0)
    results = inflate_batch(model_frame(cases), mode="continued", post_inflation=1.0)
    ok = (results["status"] == "inflated").to_numpy()
    peak_model = (results["fx_peak"] * cases["dynamic_pressure_Pa"] * cases["sp_m2"]).to_numpy()[ok]
    t_i_s = (results["t_inflation"] * cases["rp_m"] / cases["velocity_m_s"]).to_numpy()[ok]
    for g in grids.values():
        np.testing.assert_allclose(g.force_N_max, 2.0 * peak_model.max(), rtol=1e-12)
        np.testing.assert_allclose(g.time_s_max, 2.0 * t_i_s.max(), rtol=1e-12)
    assert not grids["one"].factored and grids["three"].factored
    np.testing.assert_allclose(grids["three"].log_force_factored_max, np.log(2.0 * 3.0 * peak_model.max()))
    np.testing.assert_allclose(grids["three"].log_force_factored_min,
                               np.log(FACTORED_LOW_FRACTION * 3.0 * peak_model.min()))
    assert grids["three"].factored_relative_accuracy <= 0.005


def test_one_pass_gives_the_bands_of_reefed_histories():
    # reefed stages (held at r_r on the scalar side, released, skipped): the band pass's
    # force on its grids is the recorded histories'
    cases, time_to_t_star, force_scale, axes, edges = _setup(240, "continued")
    rng = np.random.default_rng(9)
    release = rng.uniform(2.0, 30.0, len(cases))
    cases = cases.assign(reef_radius_1=rng.uniform(0.2, 0.35, len(cases)), disreef_t_star_1=release,
                         reef_radius_2=0.6,
                         disreef_t_star_2=np.where(rng.random(len(cases)) < 0.2, release,
                                                   release + rng.uniform(1.0, 30.0, len(cases))))
    counts = _zero_counts(axes, edges)
    results = inflate_batch_bands(cases, axes[0], axes[1], time_to_t_star, axes[2],
                                  force_scale, *edges, counts, mode="continued")
    pd.testing.assert_frame_equal(results, inflate_batch(cases), check_exact=True)
    assert set(results["reefed_2_status"]) >= {"reached", "skipped"}
    reference = _reference_counts(cases, time_to_t_star, force_scale, axes, edges, "continued")
    for got, want in zip(_as_bands(counts, edges, len(cases)), reference, strict=True):
        _same(got, want)


# -- a reefed experiment's t / t_i bands per stage ---------------------------------------


def test_a_reefed_batch_has_a_band_per_stage_counting_the_cases_that_inflated_in_it():
    # the kernel's t / t_i histograms, one segment per axis, cut into the stored bands in
    # stage order: at u = 1/2 of a stage's own t / t_i a case counts if it inflated from
    # the stage's start to its radius (reached, or held when the case ended), as its
    # results say; skipped stages (a third of stage 1's) count as ended there
    from pipeline.montecarlo.band_table import bands_frame
    from pipeline.montecarlo.bands import BandGrids, bands_from_counts, new_chunk_counts, simulate_with_bands

    n = 240
    rng = np.random.default_rng(8)
    cases = _dimensional_cases(n, 1.0, 1.0).assign(
        reef_radius_1=0.36, disreef_t_star_1=np.where(rng.random(n) < 1 / 3, 0.0, 15.0),
        reef_radius_2=0.6, disreef_t_star_2=40.0)
    grids = BandGrids(t_star_max=120.0, time_s_max=1.0, fx_max=4.0, force_N_max=6e4, band_points=31,
                      band_points_normalized=21, band_bins=100, reefed_stages=2)
    assert grids.normalized_axes == ("t_normalized", "t_normalized_reefed_1", "t_normalized_reefed_2",
                                     "t_normalized_full")
    counts = new_chunk_counts(grids)
    results = simulate_with_bands(cases, grids, counts)
    frame = bands_frame(grids, bands_from_counts(grids, counts, n))
    assert set(frame["axis"]) == {"t_star", "time_s", *grids.normalized_axes}
    u = grids.axis("t_normalized")
    half = int(np.flatnonzero(u == 0.5)[0])
    starts = {"reefed_1": "reefed_1_t_start", "reefed_2": "reefed_2_t_start", "full": "full_t_start"}
    reached = {"reefed_1": "reefed_1_t_reached", "reefed_2": "reefed_2_t_reached", "full": "t_inflation"}
    ends = {"reefed_1": "reefed_1_t_disreef", "reefed_2": "reefed_2_t_disreef", "full": "t_end"}
    seen = []
    for stage in ("reefed_1", "reefed_2", "full"):
        t0, t1 = results[starts[stage]].to_numpy(), results[reached[stage]].to_numpy()
        end = results[ends[stage]].fillna(results["t_end"]).to_numpy()
        inflated = (t1 - t0 > 0) & (t0 + 0.5 * (t1 - t0) <= end)
        for quantity in ("f_x", "force_N"):
            rows = frame[(frame["axis"] == f"t_normalized_{stage}") & (frame["quantity"] == quantity)]
            assert len(rows) == u.size
            assert rows["count"].iloc[half] == inflated.sum(), (stage, quantity)
        seen.append(int(inflated.sum()))
    skipped = (results["reefed_1_status"] == "skipped").sum()
    assert 0 < skipped < n and seen[0] <= n - skipped and seen[1] > seen[0]
    # the whole case's t / t_i band is the one an unreefed pass of the same cases counts
    plain = BandGrids(**{**grids.__dict__, "reefed_stages": 0})
    plain_counts = new_chunk_counts(plain)
    simulate_with_bands(cases, plain, plain_counts)
    whole = bands_frame(plain, bands_from_counts(plain, plain_counts, n))
    for quantity in ("f_x", "force_N"):
        a = frame[(frame["axis"] == "t_normalized") & (frame["quantity"] == quantity)].reset_index(drop=True)
        b = whole[(whole["axis"] == "t_normalized") & (whole["quantity"] == quantity)].reset_index(drop=True)
        pd.testing.assert_frame_equal(a, b)
