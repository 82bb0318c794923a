"""The inflation model's log t_i* as a function of C_R / C_D: the *log model* that the
estimators of :mod:`pipeline.stats.fitting` fit to measured inflation times.

:class:`InflationConditions` holds n test points (k_t, k_p, C_D and the model's other
inputs); :class:`InflationTimeModel` maps m values of C_R / C_D to the (m, n) array of
log t_i* of :func:`pipeline.model.inflate` at those points (NaN where the canopy does not
open), with C_R = (C_R / C_D) C_D and k_c = (k_c / k_p) k_p.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from pipeline.model import PAPER_B_R, PAPER_B_X, PAPER_FROUDE, PAPER_R0, PAPER_X0, inflate, inflate_batch

#: Below this many cases a serial loop over :func:`pipeline.model.inflate` is quicker than
#: the parallel batch kernel, whose per-call start-up (a few ms) dominates small batches.
_SERIAL_CASES = 1000


@dataclass(frozen=True)
class InflationConditions:
    """Conditions of n inflation-time points, all else at the model's parametric values.

    Attributes
    ----------
    k_t : total system mass ratios, shape (n,) [-]; ``inf`` for a wind tunnel.
    k_p : parachute mass ratios, shape (n,) [-].
    c_d : drag coefficients on S_p, shape (n,) or scalar [-].
    k_c_over_k_p : canopy share of the parachute mass, k_c / k_p [-]; 0.5 in [1].
    b_x, b_r : axial and radial apparent-mass coefficients [-].
    froude : Froude number [-].
    x0 : (L_s + R_0) / R_p [-].
    r0 : initial r_c [-].
    """

    k_t: np.ndarray
    k_p: np.ndarray
    c_d: np.ndarray | float
    k_c_over_k_p: float = 0.5
    b_x: float = PAPER_B_X
    b_r: float = PAPER_B_R
    froude: float = PAPER_FROUDE
    x0: float = PAPER_X0
    r0: float = PAPER_R0

    def __post_init__(self) -> None:
        k_t = np.atleast_1d(np.asarray(self.k_t, dtype=float))
        k_p = np.atleast_1d(np.asarray(self.k_p, dtype=float))
        c_d = np.broadcast_to(np.asarray(self.c_d, dtype=float), k_p.shape).copy()
        if k_t.shape != k_p.shape or k_t.ndim != 1:
            raise ValueError("InflationConditions: k_t and k_p must be 1-d arrays of one length")
        object.__setattr__(self, "k_t", k_t)
        object.__setattr__(self, "k_p", k_p)
        object.__setattr__(self, "c_d", c_d)

    @property
    def n(self) -> int:
        return int(self.k_p.shape[0])

    def subset(self, index: np.ndarray | Sequence[int]) -> InflationConditions:
        """The conditions of the points ``index``."""
        index = np.asarray(index)
        return replace(self, k_t=self.k_t[index], k_p=self.k_p[index], c_d=self.c_d[index])


class InflationTimeModel:
    """log t_i* of the inflation model [1] at fixed conditions, as a function of C_R / C_D.

    Calling it with m values of C_R / C_D returns an (m, n) array of log t_i* at the n
    points of ``conditions`` (NaN where the model does not reach full inflation). The last
    few evaluations are kept, since fits over many data sets on one design evaluate the
    same grid again and again.

    Parameters
    ----------
    conditions : the points.
    """

    def __init__(self, conditions: InflationConditions, cache_size: int = 8) -> None:
        self.conditions = conditions
        self._cache: dict[bytes, np.ndarray] = {}
        self._cache_size = cache_size

    def __call__(self, ratios: np.ndarray | float) -> np.ndarray:
        ratios = np.atleast_1d(np.asarray(ratios, dtype=float))
        key = ratios.tobytes()
        if key in self._cache:
            return self._cache[key]
        values = log_inflation_time(ratios, self.conditions)
        if ratios.size > 1:
            if len(self._cache) >= self._cache_size:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = values
        return values


def log_inflation_time(ratios: np.ndarray, conditions: InflationConditions) -> np.ndarray:
    """log t_i* of the model [1] for every pair (C_R / C_D value, point).

    Parameters
    ----------
    ratios : m values of C_R / C_D [-].
    conditions : the n points.

    Returns
    -------
    numpy.ndarray of shape (m, n): log t_i* [-], NaN where the canopy did not open.
    """
    ratios = np.atleast_1d(np.asarray(ratios, dtype=float))
    c = conditions
    m, n = ratios.size, c.n
    k_t = np.tile(c.k_t, m)
    k_p = np.tile(c.k_p, m)
    c_d = np.tile(c.c_d, m)
    c_r = np.repeat(ratios, n) * c_d
    k_c = c.k_c_over_k_p * k_p
    if m * n < _SERIAL_CASES:
        t = np.empty(m * n)
        for i in range(m * n):
            result = inflate(
                k_t[i], k_p[i], k_c=k_c[i], c_d=c_d[i], c_r=c_r[i], b_x=c.b_x, b_r=c.b_r,
                froude=c.froude, x0=c.x0, r0=c.r0, mode="paper",
            )
            t[i] = result.t_inflation if result.inflated else math.nan
    else:
        cases = pd.DataFrame({
            "k_t": k_t, "k_p": k_p, "k_c": k_c, "c_d": c_d, "c_r": c_r, "b_x": c.b_x,
            "b_r": c.b_r, "froude": c.froude, "x0": c.x0, "r0": c.r0,
        })
        out = inflate_batch(cases, mode="paper")
        t = np.where(out["status"].to_numpy() == "inflated", out["t_inflation"].to_numpy(float), np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log(t).reshape(m, n)
