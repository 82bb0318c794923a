"""envelope.json's loads per stage of a reefed opening, on hand-made results whose answers
are known: order statistics of 1..m, constructed statuses and shares, textbook formulas."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.montecarlo.envelope import envelope_metrics
from pipeline.montecarlo.stage_envelope import (
    LINE_TENSION_SOURCE,
    MIN_CASES_FOR_SHARE,
    is_reefed,
    share_entry,
)
from pipeline.stats.design_load import (
    FULL_STAGE_EVIDENCE,
    REEFED_NO_DESIGN_LOAD_REASON,
    REEFED_STAGE_EVIDENCE,
)

P, CONF = 0.99865, 0.90


def textbook_rank(n_total: int) -> int | None:
    """Smallest k with P(Binom(N, p) <= k - 1) >= confidence: X_(k) bounds the p-quantile
    (Hahn and Meeker, Statistical Intervals, 1991, Ch. 5); None when even k = N does not."""
    for k in range(1, n_total + 1):
        if stats.binom.cdf(k - 1, n_total, P) >= CONF:
            return k
    return None


def clopper_pearson(k: int, m: int) -> tuple[float, float]:
    """Exact 95 % interval of a share k / m by the beta quantiles (Clopper and Pearson, 1934)."""
    lo = 0.0 if k == 0 else stats.beta.ppf(0.025, k, m - k + 1)
    hi = 1.0 if k == m else stats.beta.ppf(0.975, k + 1, m - k)
    return lo, hi


def results_table(n: int = 3000, n_skipped: int = 50, n_released: int = 30, n_not_reached: int = 0,
                  seed: int = 0) -> tuple[pd.DataFrame, dict]:
    """Results of two reefed stages: stage 1's loads over its opened cases are 1..m N."""
    rng = np.random.default_rng(seed)
    status = np.full(n, "inflated", dtype=object)
    order = rng.permutation(n)
    failed, skipped = order[:n_not_reached], order[n_not_reached:n_not_reached + n_skipped]
    released = order[n_not_reached + n_skipped:n_not_reached + n_skipped + n_released]
    status[failed] = "stalled"
    st1 = np.full(n, "reached", dtype=object)
    st1[skipped], st1[released], st1[failed] = "skipped", "released_before_reached", "not_reached"
    st2 = np.where(status == "inflated", "reached", "not_reached").astype(object)
    opened = np.isin(st1, ("reached", "released_before_reached"))
    f1 = np.full(n, np.nan)
    f1[opened] = rng.permutation(int(opened.sum())) + 1.0
    f2 = np.where(st2 == "reached", 10_000.0 + rng.random(n), np.nan)
    full = np.where(status == "inflated", 20_000.0 + rng.random(n), np.nan)
    peak = np.fmax(np.fmax(f1, f2), full)
    r = pd.DataFrame({
        "case_id": np.arange(n), "status": status.astype(str),
        "peak_force_N": np.where(status == "inflated", peak, np.nan),
        "fx_max": np.where(status == "inflated", peak / 1e4, np.nan), "t_inflation": 5.0, "inflation_time_s": 1.0,
        "reefed_1_status": st1.astype(str), "reefed_1_peak_force_N": f1, "reefed_1_time_of_peak_s": 0.25,
        "reefed_1_line_tension_N": np.where(st1 == "reached", f1 / 10.0, np.nan),
        "reefed_2_status": st2.astype(str), "reefed_2_peak_force_N": f2, "reefed_2_time_of_peak_s": 2.0,
        "reefed_2_line_tension_N": np.where(st2 == "reached", 1.0, np.nan),
        "reefed_3_status": "none", "full_peak_force_N": full, "full_time_of_peak_s": 4.0,
        "peak_stage": "full",
    })
    return r, {"opened": opened, "skipped": skipped, "released": released, "failed": failed}


def test_a_reefed_stage_tolerance_limit_is_the_textbook_order_statistic():
    r, built = results_table(n=4000, n_not_reached=2)
    stage = envelope_metrics(r)["stages"]["reefed_1"]
    m = int(built["opened"].sum())
    summary = stage["peak_force"]["summary"]
    assert summary["n"] == m == 4000 - 50 - 2 and summary["n_failed"] == 2
    k_loaded, k_all = textbook_rank(m), textbook_rank(m + 2)
    assert k_all <= m  # the two failures do not take the limit's rank at this size
    assert summary["tl_99_865_90"] == k_loaded  # the k-th of 1..m is k
    assert summary["tl_99_865_90_failures_as_exceedances"] == k_all
    assert stage["design_load_model_only_N"] == k_all
    # at 3000 cases the two take it: no limit, and the reason says so
    r, built = results_table(n=3000, n_not_reached=2)
    stage = envelope_metrics(r)["stages"]["reefed_1"]
    assert textbook_rank(int(built["opened"].sum()) + 2) > int(built["opened"].sum())
    assert stage["design_load_model_only_N"] is None and "failures alone" in stage["reason"]
    # numpy's linear percentile (Hyndman-Fan type 7): rank h = (m - 1) q + 1 of 1..m is h itself
    assert summary["p50"] == pytest.approx((m - 1) * 0.5 + 1)
    assert summary["p99"] == pytest.approx((m - 1) * 0.99 + 1)


def test_the_stage_populations_exclude_skipped_and_count_the_cases_that_ended_before_the_release():
    r, built = results_table(n_skipped=50, n_released=30, n_not_reached=4)
    stages = envelope_metrics(r)["stages"]
    assert list(stages) == ["reefed_1", "reefed_2", "full"]  # reefed_3 is "none" throughout: absent
    counts = stages["reefed_1"]["status_counts"]
    assert counts == {"none": 0, "reached": 3000 - 84, "released_before_reached": 30, "skipped": 50,
                      "not_reached": 4}
    line = stages["reefed_1"]["line_tension"]
    assert line["summary"]["n"] == 3000 - 84 and line["summary"]["n_failed"] == 4  # reached only
    assert line["source"] == LINE_TENSION_SOURCE and "no test data" in line["source"]
    full = stages["full"]["peak_force"]["summary"]
    assert full["n"] == 2996 and full["n_failed"] == 4  # the overall population


def test_every_stage_is_model_only_with_its_reason_and_no_moments():
    r, _ = results_table()
    m = envelope_metrics(r)
    assert m["design_load_N"] is None and m["design_load_reason"] == REEFED_NO_DESIGN_LOAD_REASON
    assert m["design_load_inflated_only_N"] is None
    for label, stage in m["stages"].items():
        assert stage["design_load_N"] is None
        assert stage["reason"].startswith(FULL_STAGE_EVIDENCE if label == "full" else REEFED_STAGE_EVIDENCE)
        summary = stage["peak_force"]["summary"]
        assert "mean" not in summary and "std" not in summary
        assert not any(k.endswith(("_normal", "_lognormal")) or k.startswith("tail_test") for k in summary)
        assert "moments_not_given" in summary


def test_too_few_cases_give_no_model_only_limit_and_say_why():
    r, _ = results_table(n=500)
    stage = envelope_metrics(r)["stages"]["reefed_1"]
    assert stage["design_load_model_only_N"] is None
    assert "too few cases" in stage["reason"]


def test_the_failures_taking_the_rank_leave_no_governing_stage():
    r, _ = results_table(n=2000, n_not_reached=10)
    peak = envelope_metrics(r)["peak_stage"]
    assert peak["governing_stage"] is None and "failures alone" in peak["governing_reason"]


def test_the_governing_stage_is_that_of_the_case_at_the_limit():
    r, built = results_table(n=3000)
    # give the skipped cases the highest whole-history peak, set by stage 2
    top = built["skipped"]
    r.loc[top, "reefed_2_peak_force_N"] = 50_000.0 + np.arange(top.size)
    r.loc[top, "peak_force_N"] = r.loc[top, "reefed_2_peak_force_N"]
    r.loc[top, "peak_stage"] = "reefed_2"
    peak = envelope_metrics(r)["peak_stage"]
    assert peak["counts"] == {"full": 3000 - top.size, "reefed_2": top.size}
    k = textbook_rank(3000)
    assert peak["governing_stage"] == "reefed_2"
    limit_case = int(r["case_id"].to_numpy()[np.argsort(r["peak_force_N"].to_numpy())[k - 1]])
    assert peak["governing_case_id"] == limit_case


def test_the_skipped_share_of_the_highest_loads_is_the_constructed_one():
    r, built = results_table(n=4000, n_skipped=100)
    skipped = built["skipped"]
    # half of the skipped cases carry stage 2's and the whole history's 100 highest loads, alternating
    # with 50 unskipped ones, so the top 1 % (40 cases) holds 20 skipped
    rest = np.setdiff1d(np.flatnonzero(built["opened"]), skipped)[:50]
    high = np.empty(100, dtype=int)
    high[0::2], high[1::2] = skipped[:50], rest
    r.loc[high, "reefed_2_peak_force_N"] = 90_000.0 - np.arange(100)
    r.loc[high, "peak_force_N"] = r.loc[high, "reefed_2_peak_force_N"]
    shares = envelope_metrics(r)["skipped_share_of_highest"]
    for where in ("overall", "reefed_2"):
        p99 = shares[where]["p99"]
        m = int(np.count_nonzero(r["reefed_2_peak_force_N"] >= p99["threshold"]))
        k = (m + 1) // 2  # the alternation starts with a skipped case
        assert (p99["n_cases"], p99["n_with_skipped_stage"]) == (m, k) and m >= MIN_CASES_FOR_SHARE
        assert p99["share"] == pytest.approx(k / m)
        assert p99["share_ci95"] == pytest.approx(clopper_pearson(k, m), rel=1e-9)
        small = shares[where]["p99_865"]
        assert small["n_cases"] < MIN_CASES_FOR_SHARE and small["share"] is None and "needs at least" in small["reason"]
    assert "not_applicable" in shares["reefed_1"]


def test_the_fewest_cases_for_a_share_is_where_every_exact_interval_is_at_most_half_wide():
    def widest(m):
        return max(np.subtract(*clopper_pearson(k, m)[::-1]) for k in range(m + 1))
    assert widest(MIN_CASES_FOR_SHARE) <= 0.5 < widest(MIN_CASES_FOR_SHARE - 1)


def test_a_share_of_all_flagged_has_the_closed_form_lower_bound():
    values = np.arange(1.0, 2001.0)
    entry = share_entry(values, values > 1900, 99.0)  # the top 1 %: 20.99 and up, 21 cases... all flagged
    m = entry["n_cases"]
    assert entry["n_with_skipped_stage"] == m and entry["share"] == 1.0
    assert entry["share_ci95"][0] == pytest.approx(0.025 ** (1.0 / m))


def test_a_dimensionless_reefed_experiment_states_f_x():
    r, _ = results_table()
    r = r.rename(columns={"reefed_1_peak_force_N": "reefed_1_fx_peak", "reefed_1_time_of_peak_s": "reefed_1_t_fx_peak"})
    stage = envelope_metrics(r)["stages"]["reefed_1"]
    assert stage["peak_force"]["quantity"] == "reefed_1_fx_peak" and stage["peak_force"]["unit"] == "1"
    assert stage["time_of_peak"]["unit"] == "1"


def test_an_unreefed_envelope_has_none_of_the_stage_keys():
    r, _ = results_table()
    unreefed = r[[c for c in r.columns if not c.startswith(("reefed_", "full_")) and c != "peak_stage"]]
    assert not is_reefed(unreefed)
    m = envelope_metrics(unreefed)
    assert not {"stages", "peak_stage", "skipped_share_of_highest"} & set(m)
    k = textbook_rank(3000)
    assert m["design_load_N"] == float(np.sort(unreefed["peak_force_N"].to_numpy())[k - 1])
    assert math.isfinite(m["design_load_N"])


def test_the_headline_metrics_copy_each_stage_under_its_key_path():
    from pipeline.outputs.metrics import headline_metrics

    r, _ = results_table(n=2000)
    m = envelope_metrics(r)
    selected = headline_metrics(m)["stages"]
    assert list(selected) == list(m["stages"])
    for label, entry in selected.items():
        assert entry["design_load_model_only_N"] == m["stages"][label]["design_load_model_only_N"]
        for load in ("peak_force", "line_tension"):
            if load in m["stages"][label]:
                for key, value in entry[load]["summary"].items():
                    assert value == m["stages"][label][load]["summary"][key]
                assert set(entry[load]["summary"]) == {"p50", "p99", "p99_865"}
    unreefed = r[[c for c in r.columns if not c.startswith(("reefed_", "full_")) and c != "peak_stage"]]
    assert "stages" not in headline_metrics(envelope_metrics(unreefed))


def test_stage_columns_kept_with_no_stage_leave_the_envelope_unreefed():
    r, _ = results_table()
    unreefed = r[[c for c in r.columns if not c.startswith(("reefed_", "full_")) and c != "peak_stage"]]
    kept = unreefed.assign(reefed_1_status="none", reefed_2_status="none", peak_stage="full")
    assert not is_reefed(kept)
    assert envelope_metrics(kept) == envelope_metrics(unreefed)
