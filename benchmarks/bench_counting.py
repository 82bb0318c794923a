"""The band pass's counting measured apart: a case's values into the band histograms,
counted at once (into int64 or uint16 histograms) or as the kernel counts them (the
slots into pending rows, then counted a histogram row at a time).

Usage:  python benchmarks/bench_counting.py [--n 20000] [--bins 2000] [--repeat 5]

On smooth synthetic histories (a lognormal amplitude times a fixed shape per grid, on the
default run's six band grids: 121, 121, 81, 81, 121 and 81 points, 606 values a case)
over uniform edges, on one thread, best of --repeat: the kernel's own functions
(``_count_row``, ``_slot_row``) in loops compiled here. Prints microseconds a case.
Timings from different machines or runs are not comparable: compare within one run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.model.kernel import NEAR_COUNT_DTYPE, PENDING_CASES, _count_row, _slot_row  # noqa: E402

GRIDS = (121, 121, 81, 81, 121, 81)


@njit
def count_at_once(values, edges, counts):
    """Every case's values into the histograms, case by case (the kernel before)."""
    for i in range(values[0].shape[0]):
        for b in range(len(counts)):
            _count_row(values[b][i], 1.0, edges, counts[b])


@njit
def count_pending(values, edges, counts, pending):
    """The kernel's way: each case's slots into a pending row; every PENDING_CASES rows,
    the rows counted a histogram row at a time."""
    n_pending = 0
    for i in range(values[0].shape[0]):
        at = 0
        for b in range(len(counts)):
            at = _slot_row(values[b][i], 1.0, edges, pending[n_pending], at)
        n_pending += 1
        if n_pending == pending.shape[0] or i == values[0].shape[0] - 1:
            at = 0
            for b in range(len(counts)):
                histogram = counts[b]
                for g in range(histogram.shape[0]):
                    row = histogram[g]
                    for k in range(n_pending):
                        row[pending[k, at + g]] += 1
                at += histogram.shape[0]
            n_pending = 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20_000)
    parser.add_argument("--bins", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    import numba

    numba.set_num_threads(1)
    rng = np.random.default_rng(1)
    amplitude = rng.lognormal(0.0, 0.3, args.n)
    values = tuple(np.ascontiguousarray(amplitude[:, None] * (np.sin(np.linspace(0.0, 3.0, g)) ** 2
                                                              + 0.05)[None, :] / 2.2)
                   for g in GRIDS)
    edges = np.linspace(0.0, 1.0, args.bins + 1)

    def histograms(dtype):
        return tuple(np.zeros((g, edges.size + 2), dtype=dtype) for g in GRIDS)

    pending = np.zeros((PENDING_CASES, sum(GRIDS)), dtype=NEAR_COUNT_DTYPE)
    runs = {
        "at once, int64": lambda c: count_at_once(values, edges, c),
        f"at once, {np.dtype(NEAR_COUNT_DTYPE).name}": lambda c: count_at_once(values, edges, c),
        f"pending rows, {np.dtype(NEAR_COUNT_DTYPE).name} (the kernel)":
            lambda c: count_pending(values, edges, c, pending),
    }
    dtypes = [np.int64, NEAR_COUNT_DTYPE, NEAR_COUNT_DTYPE]
    if args.n > np.iinfo(NEAR_COUNT_DTYPE).max:
        raise SystemExit(f"--n: at most {np.iinfo(NEAR_COUNT_DTYPE).max} (a slot's count in "
                         f"{np.dtype(NEAR_COUNT_DTYPE).name}), got {args.n}")
    reference = None
    for (name, run), dtype in zip(runs.items(), dtypes, strict=True):
        counts = histograms(dtype)
        run(counts)  # compile
        best = float("inf")
        for _ in range(args.repeat):
            for c in counts:
                c[:] = 0
            start = time.perf_counter()
            run(counts)
            best = min(best, time.perf_counter() - start)
        print(f"{name:40s} {1e6 * best / args.n:6.2f} us a case ({sum(GRIDS)} counts, "
              f"{args.bins} bins)")
        reference = counts if reference is None else reference
        if not all(np.array_equal(a, b) for a, b in zip(reference, counts, strict=True)):
            raise SystemExit(f"{name}: other counts than the int64 histograms'")

if __name__ == "__main__":
    main()
