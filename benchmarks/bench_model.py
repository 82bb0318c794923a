"""Cases per second of inflate_batch against scipy's solve_ivp on the same equations.

Usage:  python benchmarks/bench_model.py [--n 100000] [--n-scipy 200] [--rtol 1e-8] [--repeat 5]

Prints the batch rate on one thread and on all threads (best of --repeat runs, the thread
counts alternating, so that a shared machine's load falls on both alike) of the kernel on
its parameter matrix (``run_kernel``) and of ``inflate_batch`` (the same, with the
DataFrames in and out, serial pandas work), beside the host's own scaling over the same
threads on a pure arithmetic loop (the ceiling of the kernel's); where the time
of a case goes (accepted steps, right-hand-side evaluations; the kernel's vector parts on
their own: a Dormand-Prince step of LANES cases side by side, ``lane_step``, and its
ordinary bookkeeping, ``lane_advance``, per case-step and per right-hand side; one scalar
right-hand side alone on states of the same cases; the rest, the scalar side: events,
peak search, starts and ends), and the per-case time of scipy.integrate.solve_ivp (RK45,
same rtol and atol) on a sample of the same cases, with the equations written out
separately in tests/reference_model.py; and the kernel's time per case of the same cases
opening in three stages (two reefed, ``reefed_family``), on one thread.

With ``--before COMMIT``: the kernel of that commit (``benchmarks/kernel_before.py``)
and this one on the same unreefed cases in one process, one thread, in turns for
``--pairs`` pairs (each kernel three times in turn, the best of each; which goes first
alternating), after checking that their results and statuses are bit-equal; prints, in
CPU time and in wall time, the median of the paired ratios (this / before) with its
distribution-free 95 % interval.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.model import (
    DEFAULT_ATOL,
    inflate_batch,
    inflate_batch_history,
    kernel,
)
from pipeline.model.api import batch_parameters, run_kernel
from tests.reference_model import solve_reference


def dgb_family(n: int, seed: int = 0) -> pd.DataFrame:
    """Dispersed cases around the paper's disk-gap-band family (Table 1's DGB rows)."""
    rng = np.random.default_rng(seed)
    k_p = 10 ** rng.uniform(-1.0, 2.0, n)
    k_t = np.where(rng.random(n) < 0.25, np.inf, k_p * 10 ** rng.uniform(0.3, 1.5, n))
    c_d = 1.1 * rng.normal(1.0, 0.1, n)
    return pd.DataFrame({
        "k_t": k_t, "k_p": k_p, "c_d": c_d, "c_r": c_d * rng.uniform(0.70, 0.85, n),
        "b_x": rng.uniform(0.25, 1.0, n), "b_r": rng.uniform(0.5, 2.0, n),
        "r0": rng.uniform(0.2, 0.3, n), "froude": 100.0,
    })


def reefed_family(cases: pd.DataFrame) -> pd.DataFrame:
    """The same cases opening in three stages: two reefed stages (r_r 0.4 released at
    t* = 15, r_r 0.65 at t* = 40; docs/reefing.md), then the full opening."""
    return cases.assign(reef_radius_1=0.4, disreef_t_star_1=15.0, reef_radius_2=0.65,
                        disreef_t_star_2=40.0)


@numba.njit
def _rhs_chain(states, rows, params, repeat):
    """``repeat`` passes of six dependent right-hand sides from each state, as the stages
    of a step depend on each other (timed by the caller); returns a sum of f_x."""
    dydt = np.empty(kernel.N_STATE)
    y = np.empty(kernel.N_STATE)
    total = 0.0
    for _ in range(repeat):
        for j in range(states.shape[0]):
            p = params[rows[j]]
            kt, fr = p[kernel.P_K_T], p[kernel.P_FROUDE]
            mu_t = 0.0 if math.isinf(kt) else 1.0 / kt
            inv_fr2 = 0.0 if math.isinf(fr) else 1.0 / (fr * fr)
            for i in range(kernel.N_STATE):
                y[i] = states[j, i]
            for _stage in range(6):
                fx, _ = kernel.rhs(y, p, mu_t, inv_fr2, dydt)
                total += fx
                for i in range(kernel.N_STATE):
                    y[i] = states[j, i] + 1e-9 * dydt[i]
    return total


def rhs_nanoseconds(cases: pd.DataFrame, rtol: float, atol: float, repeat: int) -> float:
    """Time of one right-hand side [ns] on states along the openings of ``cases`` (40 per
    case, from their dense output), best of ``repeat`` passes, on one thread."""
    _, hist = inflate_batch_history(cases, np.linspace(0.0, 1.0, 41)[:-1], normalized=True,
                                    rtol=rtol, atol=atol)
    states = hist[:, :, 1:6].reshape(-1, kernel.N_STATE)
    rows = np.repeat(np.arange(len(cases)), hist.shape[1])
    finite = np.isfinite(states).all(axis=1)
    states, rows = np.ascontiguousarray(states[finite]), rows[finite]
    params = np.ascontiguousarray(batch_parameters(cases, rtol=rtol, atol=atol))
    _rhs_chain(states[:2], rows[:2], params, 1)  # compile
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        _rhs_chain(states, rows, params, 1)
        best = min(best, (time.perf_counter() - start) / (6 * len(states)))
    return 1e9 * best


@numba.njit
def _lane_passes(lanes, repeat):
    for _ in range(repeat):
        kernel.lane_step(lanes)


@numba.njit
def _advance_passes(lanes, repeat):
    for _ in range(repeat):
        kernel.lane_advance(lanes)


def lane_nanoseconds(cases: pd.DataFrame, rtol: float, atol: float, repeat: int) -> tuple[float, float]:
    """Time [ns] of ``lane_step`` and of ``lane_advance`` per case-step (a call over LANES
    cases divided by LANES), on lanes holding states along the openings of ``cases``,
    best of ``repeat`` passes of 20,000 calls, one thread."""
    _, hist = inflate_batch_history(cases.iloc[: kernel.LANES], np.linspace(0.0, 1.0, 3)[1:2],
                                    normalized=True, rtol=rtol, atol=atol)
    params = batch_parameters(cases.iloc[: kernel.LANES], rtol=rtol, atol=atol)
    lanes = np.zeros(kernel.N_LANE_ROWS * kernel.LANES)
    for lane in range(kernel.LANES):
        p = params[lane]
        work = kernel.new_work()
        runs = np.zeros(1, dtype=kernel.RUN_DTYPE)
        run = runs[0]
        work[kernel.W_Y, :kernel.N_STATE] = hist[lane, 0, 1:6]
        kt, fr = p[kernel.P_K_T], p[kernel.P_FROUDE]
        run["mu_t"] = 0.0 if math.isinf(kt) else 1.0 / kt
        run["inv_fr2"] = 0.0 if math.isinf(fr) else 1.0 / (fr * fr)
        kernel.rhs(work[kernel.W_Y], p, run["mu_t"], run["inv_fr2"], work[kernel.W_K_FIRST])
        run["h"] = 0.05
        run["t_stop"] = 1e9
        run["r_target"] = 1.0
        kernel.load_lane(lanes, lane, p, run, work, True)
    best_step = best_advance = math.inf
    calls = 20_000
    _lane_passes(lanes.copy(), 1)
    _advance_passes(lanes.copy(), 1)
    for _ in range(repeat):
        trial = lanes.copy()  # the same step every pass: lane_step does not move the state
        start = time.perf_counter()
        _lane_passes(trial, calls)
        best_step = min(best_step, (time.perf_counter() - start) / calls)
        trial = lanes.copy()
        kernel.lane_step(trial)
        start = time.perf_counter()
        _advance_passes(trial, calls)
        best_advance = min(best_advance, (time.perf_counter() - start) / calls)
    return 1e9 * best_step / kernel.LANES, 1e9 * best_advance / kernel.LANES


@numba.njit(parallel=True)
def _arithmetic_blocks(n_blocks, iterations):
    """A pure arithmetic load in parallel blocks (no memory traffic, no allocation): the
    host's own scaling over threads, against which the kernel's is read."""
    out = np.empty(n_blocks)
    for b in numba.prange(n_blocks):
        x = 1.0 + b * 1e-9
        for _ in range(iterations):
            x = x * 1.0000001 + 1e-9
        out[b] = x
    return out


def host_scaling(threads: int, repeat: int) -> float:
    """Time on one thread over time on ``threads`` of :func:`_arithmetic_blocks` (256
    blocks, about a second on one thread), best of ``repeat`` each, alternating."""
    _arithmetic_blocks(2, 10)
    best = {1: math.inf, threads: math.inf}
    for _ in range(repeat):
        for n_threads in best:
            numba.set_num_threads(n_threads)
            start = time.perf_counter()
            _arithmetic_blocks(256, 2_000_000)
            best[n_threads] = min(best[n_threads], time.perf_counter() - start)
    numba.set_num_threads(threads)
    return best[1] / best[threads]


def compare_before(commit: str, n: int, rtol: float, atol: float, pairs: int) -> None:
    """This kernel against ``commit``'s on the same unreefed cases (module notes)."""
    from benchmarks.kernel_before import load_kernel, median_interval, run_before
    from pipeline.model.api import block_count

    before = load_kernel(commit)
    blocks = block_count(n)  # run_kernel's: the lanes drain at the end of every block
    params = np.ascontiguousarray(batch_parameters(dgb_family(n), rtol=rtol, atol=atol))
    numba.set_num_threads(1)
    out_before, status_before = run_before(before, params, blocks)  # compiles or loads its cache
    out, status = run_kernel(params)
    same = (np.array_equal(status, status_before)
            and out[:, :before.N_OUT].tobytes() == out_before.tobytes())
    print(f"{n} cases, rtol {rtol:g}: results and statuses bit-equal to {commit}'s: {same}")
    if not same:
        raise SystemExit(1)
    # A pair: each kernel three times in turn (which starts alternating by pair), the best of
    # each; CPU time of the process (which the hypervisor's steal does not count) and wall
    # time. Bursts of steal hit single runs: the best of three keeps the pair clean.
    clocks = {"cpu": time.process_time, "wall": time.perf_counter}
    best = {(clock, which): [] for clock in clocks for which in ("this", "before")}
    for i in range(pairs):
        runs = {key: math.inf for key in best}
        order = ("this", "before") if i % 2 == 0 else ("before", "this")
        for _ in range(3):
            for which in order:
                started = {clock: read() for clock, read in clocks.items()}
                if which == "this":
                    run_kernel(params)
                else:
                    run_before(before, params, blocks)
                for clock, read in clocks.items():
                    runs[clock, which] = min(runs[clock, which], read() - started[clock])
        for key, value in runs.items():
            best[key].append(value)
    for clock in clocks:
        this, then = np.array(best[clock, "this"]), np.array(best[clock, "before"])
        median, low, high = median_interval(this / then)
        print(f"{clock} time, one thread, {pairs} pairs (best of 3 each): this {1e6 * np.median(this) / n:.2f} "
              f"us a case, {commit} {1e6 * np.median(then) / n:.2f} (medians); paired ratio this / {commit}: "
              f"median {median:.3f}, 95 % interval [{low:.3f}, {high:.3f}]")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000)
    parser.add_argument("--n-scipy", type=int, default=200)
    parser.add_argument("--rtol", type=float, default=1e-8)
    parser.add_argument("--atol", type=float, default=DEFAULT_ATOL)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--before", help="a commit whose kernel to time against this one's")
    parser.add_argument("--pairs", type=int, default=61, help="pairs of --before runs")
    args = parser.parse_args()
    if args.before:
        compare_before(args.before, args.n, args.rtol, args.atol, args.pairs)
        return

    cases = dgb_family(args.n)
    inflate_batch(cases.iloc[:16], rtol=args.rtol, atol=args.atol)  # compile or load cache
    params = np.ascontiguousarray(batch_parameters(cases, rtol=args.rtol, atol=args.atol))
    threads = numba.config.NUMBA_NUM_THREADS
    # (what, thread count) -> best seconds: the kernel on its parameter matrix, and
    # inflate_batch with its DataFrames in and out (serial pandas work on either side)
    seconds = {(what, n): math.inf for what in ("kernel", "inflate_batch") for n in (1, threads)}
    for _ in range(args.repeat):
        for what, n_threads in seconds:
            numba.set_num_threads(n_threads)
            start = time.perf_counter()
            if what == "kernel":
                run_kernel(params)
            else:
                result = inflate_batch(cases, rtol=args.rtol, atol=args.atol)
            seconds[what, n_threads] = min(seconds[what, n_threads], time.perf_counter() - start)
    scaling = host_scaling(threads, args.repeat)
    numba.set_num_threads(1)
    reefed = np.ascontiguousarray(batch_parameters(reefed_family(cases), rtol=args.rtol,
                                                   atol=args.atol))
    reefed_seconds = math.inf
    for _ in range(args.repeat):
        start = time.perf_counter()
        reefed_out, _ = run_kernel(reefed)
        reefed_seconds = min(reefed_seconds, time.perf_counter() - start)
    rhs_ns = rhs_nanoseconds(cases.iloc[:2000], args.rtol, args.atol, args.repeat)
    step_ns, advance_ns = lane_nanoseconds(cases, args.rtol, args.atol, args.repeat)
    numba.set_num_threads(threads)
    counts = result["status"].value_counts().to_dict()

    sample = cases.iloc[: args.n_scipy]
    start = time.perf_counter()
    for row in sample.to_dict("records"):
        solve_reference(row, rtol=args.rtol, atol=args.atol, method="RK45", peak=False)
    scipy_per_case = (time.perf_counter() - start) / len(sample)
    kernel_per_case = seconds["kernel", 1] / args.n
    api_per_case = seconds["inflate_batch", 1] / args.n
    steps = result["n_steps"].mean()
    evaluations = result["n_rhs"].mean()

    print(f"cases: {args.n} (statuses {counts}), rtol {args.rtol:g}, atol {args.atol:g}")
    print(f"mean accepted steps per case: {steps:.1f}, rejected {result['n_rejected'].mean():.2f}, "
          f"right-hand sides {evaluations:.0f}")
    for what, per_case in (("kernel", kernel_per_case), ("inflate_batch", api_per_case)):
        print(f"{what + ',':14s} 1 thread:  {1 / per_case:10,.0f} cases/s  ({1e6 * per_case:.2f} "
              f"us/case, {1e9 * per_case / steps:.0f} ns/step); {threads} threads: "
              f"{args.n / seconds[what, threads]:10,.0f} cases/s "
              f"(x{seconds[what, 1] / seconds[what, threads]:.2f})")
    print(f"the host's own scaling, a pure arithmetic loop in the same blocks: {threads} threads "
          f"x{scaling:.2f} one (the ceiling of the kernel's)")
    reefed_steps = float(np.mean(reefed_out[:, kernel.O_N_STEPS]))
    print(f"reefed (two stages, reefed_family), kernel, 1 thread: {1e6 * reefed_seconds / args.n:.2f} "
          f"us/case (x{reefed_seconds / args.n / kernel_per_case:.2f} the unreefed), "
          f"{reefed_steps:.1f} accepted steps per case")
    tried = steps + result["n_rejected"].mean()  # steps computed, accepted or not
    vector_us = tried * (step_ns + advance_ns) / 1e3
    print(f"one scalar right-hand side alone: {rhs_ns:.1f} ns")
    print(f"lane_step per case-step ({kernel.LANES} lanes): {step_ns:.1f} ns, "
          f"{step_ns / 7:.1f} ns per right-hand side (6 stages, the middle); lane_advance "
          f"{advance_ns:.1f} ns")
    print(f"per case (kernel): vector parts {vector_us:.2f} us "
          f"({vector_us / (1e6 * kernel_per_case):.0%}), scalar side "
          f"{1e6 * kernel_per_case - vector_us:.2f} us (events, peak search, starts and ends, "
          f"the lane loop)")
    print(f"scipy solve_ivp RK45:     {1 / scipy_per_case:12,.0f} cases/s  "
          f"({1e6 * scipy_per_case:.0f} us/case, {len(sample)} cases, no peak search)")
    print(f"speed-up per case, one thread: kernel x{scipy_per_case / kernel_per_case:.0f}, "
          f"inflate_batch x{scipy_per_case / api_per_case:.0f}")
    if not math.isfinite(scipy_per_case):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
