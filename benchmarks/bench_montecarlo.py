"""Sample + simulate of the default experiment against the bare kernel on the same cases.

Usage:  python benchmarks/bench_montecarlo.py [--n 1000000] [--out /tmp/bench_mc]
        [--engine local|dask] [--chunk-size N] [--rounds 1]

After an untimed warm-up run of 2048 cases (numba's cache loaded, not compiled, in the
timed stages), runs in each round each stage as its own process under /usr/bin/time -v
(when present) and prints the wall time, CPU time (user + system) and peak resident
memory of each, then times the bare kernel (``pipeline.model.inflate_batch`` on the
model inputs of the same cases.parquet, every numba thread, warm, in the mode of the
simulation's params: continued by default) in this process, and prints the ratio
(sample + simulate) / kernel of wall times and of CPU times. The warm-up's wall time is
the stages' fixed cost (starting, importing, loading the compiled kernel, for few
cases): the ratio of the rest to the kernel is printed too.

Each round also times the stage's band pass alone in this process (``BandPass.run`` on
every case, balanced over the threads as the local engine runs a stage: the results and
every band the stage counts), next to the kernel. The floor of the ratio is (band pass +
the fixed cost) / kernel, and what the stages add above it (sampling, reading, writing)
is the ratio less the floor. The band pass is timed a second time without the bands of
the factored force: the floor before those bands, their share of it, and the ratio less
that share (the ratio on the floor before them). With ``--rounds`` R > 1, the median
and range of the R rounds' ratios. On a host whose hypervisor takes time from the guest
(steal), the wall ratio of one round can move by 20 %; CPU time, which does not count
the stolen time, moves less. Timings from different machines or runs are not
comparable: compare the ratio, measured in one run.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def run(label: str, args: list[str]) -> tuple[float, float | None, float | None]:
    """Run ``python -m pipeline ARGS`` as a process; returns (wall [s], CPU [s] (user +
    system, all its threads), peak RSS [MB]); the last two None without /usr/bin/time."""
    cmd = [sys.executable, "-m", "pipeline", *args]
    timer = shutil.which("time") or ("/usr/bin/time" if Path("/usr/bin/time").exists() else None)
    if timer:
        cmd = [timer, "-v", *cmd]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode:
        sys.stderr.write(proc.stdout + proc.stderr)
        raise SystemExit(f"{label} failed ({proc.returncode})")
    match = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
    peak_mb = int(match.group(1)) / 1024 if match else None
    times = [float(m) for m in re.findall(r"(?:User|System) time \(seconds\): ([\d.]+)", proc.stderr)]
    cpu = sum(times) if len(times) == 2 else None
    last = [line for line in proc.stdout.splitlines() if line.strip()][-1:]
    print(f"{label:9s} {wall:7.1f} s  CPU {cpu or float('nan'):7.1f} s  peak "
          f"{peak_mb or float('nan'):5.0f} MB   {' '.join(last)[:110]}", flush=True)
    return wall, cpu, peak_mb


class BareKernel:
    """``inflate_batch`` on the model inputs of a cases.parquet (every numba thread, warm,
    in the simulation's mode), timed by :meth:`time`."""

    def __init__(self, cases_path: Path, mode: str, post_inflation: float) -> None:
        import numba
        import pandas as pd

        from pipeline.model import inflate_batch
        from pipeline.montecarlo.evaluate import model_frame

        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        self.threads = numba.get_num_threads()
        self.cases = model_frame(pd.read_parquet(cases_path))
        self.run = lambda cases: inflate_batch(cases, mode=mode, post_inflation=post_inflation)
        self.run(self.cases.iloc[:64])  # load or compile

    def time(self) -> tuple[float, float]:
        """(wall [s], CPU [s] of this process's threads) of one run on every case."""
        wall, cpu = time.perf_counter(), time.process_time()
        self.run(self.cases)
        return time.perf_counter() - wall, time.process_time() - cpu


class BarePass:
    """The simulate stage's band pass alone (``BandPass.run`` of every case, on every numba
    thread as the local engine runs them, warm: the results and the bands of ``grids``),
    timed by :meth:`time`. :meth:`of_stage` builds it with every band the stage counts,
    :meth:`without_factored` the same on the model's bands alone."""

    def __init__(self, cases, grids) -> None:
        import numba

        from pipeline.montecarlo.bands import BandPass, new_chunk_counts

        self.grids = grids
        self.band_pass = BandPass(cases, grids)
        self.new_counts = lambda: new_chunk_counts(self.grids)
        self.band_pass.run(0, 64, self.new_counts())  # load or compile
        self.threads = numba.get_num_threads()

    @classmethod
    def of_stage(cls, cases_path: Path, settings) -> BarePass:
        """On every case of a cases.parquet, with the band grids the stage would use."""
        import numpy as np

        from pipeline.montecarlo.bands import band_grids_from_pilot
        from pipeline.montecarlo.store import case_count, read_case_columns

        grids = band_grids_from_pilot(cases_path, settings.band_points,
                                      settings.band_points_normalized, settings.band_bins,
                                      settings.mode, settings.post_inflation,
                                      settings.band_relative_accuracy)
        return cls(read_case_columns(cases_path, np.arange(case_count(cases_path))), grids)

    def without_factored(self) -> BarePass:
        """The same cases and grids without the bands of the factored force: the floor
        before them."""
        import dataclasses

        return BarePass(self.band_pass.cases, dataclasses.replace(self.grids, factored=False))

    def values_and_counts(self) -> tuple[int, int]:
        """(band values, counts) a case: the values on t*, on time (twice with the factored
        bands: the factored history's own times) and on t / t_i (each axis); the counts,
        the rows of the kernel's histograms (a value counted once per band on its grid)."""
        grids = self.grids
        rows = {axis: len(grids.axis(axis)) * (len(grids.normalized_axes) if axis == "t_normalized" else 1)
                for axis in ("t_star", "time_s", "t_normalized")}
        values = sum(rows.values()) + (rows["time_s"] if grids.factored else 0)
        return values, sum(counts.shape[1] for counts in self.new_counts())

    def time(self) -> float:
        """Wall time [s] of one band pass over every case, run as the local engine runs a
        stage's chunks: a Python thread per numba thread, each on one numba thread with
        counts of its own, taking the next PROGRESS_BLOCK cases while any are left (one
        call on every thread would split the cases evenly between them, and wait for the
        slower where the host takes time from one vCPU)."""
        import numba

        from pipeline.montecarlo.engines import PROGRESS_BLOCK

        n = self.band_pass.n_cases
        starts = iter(range(0, n, PROGRESS_BLOCK))
        lock = threading.Lock()
        errors: list[BaseException] = []

        def work() -> None:
            try:
                numba.set_num_threads(1)
                counts = self.new_counts()
                while True:
                    with lock:
                        lo = next(starts, None)
                    if lo is None:
                        return
                    self.band_pass.run(lo, min(n, lo + PROGRESS_BLOCK), counts)
            except BaseException as error:  # reported below, not lost with the thread
                errors.append(error)

        workers = [threading.Thread(target=work) for _ in range(self.threads)]
        start = time.perf_counter()
        for worker in workers:
            worker.start()
        for worker in workers:
            worker.join()
        if errors:
            raise errors[0]
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--out", default="/tmp/bench_mc")
    parser.add_argument("--experiment", default="experiments/default.yaml")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--engine", default="local", choices=("local", "dask"))
    parser.add_argument("--chunk-size", type=int, default=None)
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    import numpy as np

    from pipeline.montecarlo.simulate import simulation_settings

    settings = simulation_settings(args.params)  # the simulate stage's own reading of params.yaml
    mode, post_inflation = settings.mode, float(settings.post_inflation)

    # Not timed: a small run first, so that the timed stages load numba's cache rather
    # than compile (a changed kernel compiles for minutes).
    warm = f"{args.out}_warmup"
    shutil.rmtree(warm, ignore_errors=True)
    fixed = [run("warm-up", ["sample", "--experiment", args.experiment, "--out", warm, "--n", "2048"]),
             run("warm-up", ["simulate", "--out", warm, "--params", args.params])]
    shutil.rmtree(warm, ignore_errors=True)
    fixed_s = sum(f[0] for f in fixed)
    kernel = None
    ratios = []
    for round_ in range(1, args.rounds + 1):
        shutil.rmtree(args.out, ignore_errors=True)
        sample = run("sample", ["sample", "--experiment", args.experiment, "--out", args.out,
                                "--n", str(args.n)])
        sim_args = ["simulate", "--out", args.out, "--params", args.params, "--engine", args.engine]
        if args.chunk_size:
            sim_args += ["--chunk-size", str(args.chunk_size)]
        simulate = run("simulate", sim_args)
        if kernel is None:
            kernel = BareKernel(Path(args.out) / "cases.parquet", mode, post_inflation)
            bare_pass = BarePass.of_stage(Path(args.out) / "cases.parquet", settings)
            model_pass = bare_pass.without_factored()
            print("band pass: {} values and {} counts a case; without the factored bands: {} and "
                  "{}".format(*bare_pass.values_and_counts(), *model_pass.values_and_counts()))
        # the three in turn, their order alternating over the rounds (the host drifts)
        if round_ % 2:
            kernel_wall, kernel_cpu = kernel.time()
            pass_wall = bare_pass.time()
            model_pass_wall = model_pass.time()
        else:
            model_pass_wall = model_pass.time()
            pass_wall = bare_pass.time()
            kernel_wall, kernel_cpu = kernel.time()
        print(f"kernel    {kernel_wall:7.1f} s  CPU {kernel_cpu:7.1f} s  (inflate_batch, "
              f"{kernel.threads} threads, warm, mode {mode})")
        wall = (sample[0] + simulate[0]) / kernel_wall
        cpu = ((sample[1] + simulate[1]) / kernel_cpu) if sample[1] and simulate[1] else float("nan")
        floor = (pass_wall + fixed_s) / kernel_wall
        model_floor = (model_pass_wall + fixed_s) / kernel_wall
        share = floor - model_floor
        ratios.append((wall, cpu, floor, wall - floor, model_floor, share, wall - share))
        print(f"band pass {pass_wall:7.1f} s  (BandPass.run of every case, {kernel.threads} threads, "
              f"balanced, warm: {pass_wall / kernel_wall:.3f} times the kernel); the floor, (band pass + "
              f"fixed) / kernel, {floor:.3f}")
        print(f"model's   {model_pass_wall:7.1f} s  (the band pass without the factored bands: "
              f"{model_pass_wall / kernel_wall:.3f} times the kernel); their floor {model_floor:.3f}, "
              f"the factored bands' share {share:.3f}; (sample + simulate) / kernel less it "
              f"{wall - share:.3f}")
        peak = max((m for m in (sample[2], simulate[2]) if m is not None), default=float("nan"))
        print(f"round {round_}   (sample + simulate) / kernel: wall {wall:.3f} (sample "
              f"{sample[0] / kernel_wall:.3f}, simulate {simulate[0] / kernel_wall:.3f}; less the "
              f"fixed {fixed_s:.1f} s, {(sample[0] + simulate[0] - fixed_s) / kernel_wall:.3f}), CPU "
              f"{cpu:.3f}; peak {peak:.0f} MB ({args.n:,} cases, engine {args.engine})", flush=True)
    if len(ratios) > 1:
        table = np.array(ratios)
        names = ("(sample + simulate) / kernel, wall", "CPU", "the floor", "above the floor",
                 "the floor without the factored bands", "the factored bands' share",
                 "(sample + simulate) / kernel less that share")
        print(f"median of {len(ratios)} rounds (range): " + "; ".join(
            f"{name} {np.median(column):.3f} ({column.min():.3f} to {column.max():.3f})"
            for name, column in zip(names, table.T, strict=True)))


if __name__ == "__main__":
    main()
