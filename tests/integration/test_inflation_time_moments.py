"""Under the reconstruction scheme C_R / C_D is log-Student-t in its law, yet the inflation
time keeps every moment: a case inflates only on a bounded range of C_R / C_D, and there
t_i* is bounded, tending to a finite value at the lower end (no divergence). These are
the premises of the argument in :mod:`pipeline.stats.existence`, checked on the model at
the default experiment's median case; with a t_i* that diverged at the lower end, or a
case that inflated at any C_R / C_D, they fail."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.analysis.reconstruction import opening_limit
from pipeline.model.api import inflate

# the default experiment's median case (cases.parquet of experiments/default.yaml)
K_T, K_P, K_C, FROUDE, C_D = 134.1, 16.0, 7.95, 95.0, 0.964
X0 = 1.5 / 0.35


def _run(ratio: float):
    return inflate(K_T, K_P, k_c=K_C, c_d=C_D, c_r=C_D * ratio, froude=FROUDE, x0=X0, mode="paper")


def _lower_end() -> float:
    """The least C_R / C_D that inflates, by bisection (inflates above, not below)."""
    lo, hi = 0.4, opening_limit(X0)
    assert _run(hi).status == "inflated" and _run(lo).status != "inflated"
    for _ in range(36):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _run(mid).status == "inflated" else (mid, hi)
    return hi


def test_the_inflation_time_is_bounded_on_the_cases_that_inflate():
    low = _lower_end()
    near = [_run(low * (1.0 + d)) for d in (1e-9, 1e-8, 1e-7)]
    assert all(r.status == "inflated" for r in near)
    t_low = near[0].t_inflation
    # t_i* tends to a finite value at the lower end: it does not diverge there
    assert math.isfinite(t_low) and near[2].t_inflation == pytest.approx(t_low, rel=1e-3)
    ratios = low * np.geomspace(1.0 + 1e-6, 1e4 / low, 25)
    runs = [_run(r) for r in ratios]
    inflated = np.array([r.status == "inflated" for r in runs])
    # the inflated ratios are one interval up to the stall, and beyond it none inflates
    assert inflated[0] and not inflated[-1]
    stall = int(np.argmin(inflated))
    assert inflated[:stall].all() and not inflated[stall:].any()
    assert all(r.status == "stalled" for r in runs[stall:])
    times = np.array([r.t_inflation for r in runs[:stall]])
    forces = np.array([r.fx_max for r in runs[:stall]])
    # t_i* falls as C_R / C_D rises, so its value at the lower end bounds it; the force is finite throughout
    assert np.all(np.diff(times) < 0) and times.max() <= t_low * (1 + 1e-9) and times.min() > 0
    assert np.all(np.isfinite(forces))
