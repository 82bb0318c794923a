"""Sample + simulate of the default experiment against the bare kernel on the same cases.

Usage:  python benchmarks/bench_montecarlo.py [--n 1000000] [--out /tmp/bench_mc]
        [--engine local|dask] [--chunk-size N] [--kernel-repeats 1]

After an untimed warm-up run of 2048 cases (numba's cache loaded, not compiled, in the
timed stages), runs each stage as its own process under /usr/bin/time -v (when present)
and prints the wall time and peak resident memory of each, then times the bare kernel
(``pipeline.model.inflate_batch`` on the model inputs of the same cases.parquet, every
numba thread, warm, in the mode of the simulation's params: continued by default) in
this process, and prints the ratio (sample + simulate) / kernel. The warm-up's wall
time is the stages' fixed cost (starting, importing, loading the compiled kernel, for
few cases): the ratio of the rest to the kernel is printed too. Timings from different
machines or runs are not comparable: compare the ratio, measured in one run.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def run(label: str, args: list[str]) -> tuple[float, float | None]:
    """Run ``python -m pipeline ARGS`` as a process; returns (wall [s], peak RSS [MB])."""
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
    last = [line for line in proc.stdout.splitlines() if line.strip()][-1:]
    print(f"{label:9s} {wall:7.1f} s  peak {peak_mb or float('nan'):7.0f} MB   {' '.join(last)}",
          flush=True)
    return wall, peak_mb


def bare_kernel_seconds(cases_path: Path, mode: str, post_inflation: float,
                        repeats: int) -> tuple[float, int]:
    """Best wall time [s] of ``inflate_batch`` on every case of ``cases_path`` (warm)."""
    import numba
    import pandas as pd

    from pipeline.model import inflate_batch
    from pipeline.montecarlo.evaluate import model_frame

    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    cases = model_frame(pd.read_parquet(cases_path))
    inflate_batch(cases.iloc[:64], mode=mode, post_inflation=post_inflation)  # load or compile
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        inflate_batch(cases, mode=mode, post_inflation=post_inflation)
        best = min(best, time.perf_counter() - start)
    return best, numba.get_num_threads()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--out", default="/tmp/bench_mc")
    parser.add_argument("--experiment", default="experiments/default.yaml")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--engine", default="local", choices=("local", "dask"))
    parser.add_argument("--chunk-size", type=int, default=None)
    parser.add_argument("--kernel-repeats", type=int, default=1)
    args = parser.parse_args()
    from pipeline.montecarlo.simulate import simulation_settings

    settings = simulation_settings(args.params)  # the simulate stage's own reading of params.yaml
    mode, post_inflation = settings.mode, float(settings.post_inflation)

    # Not timed: a small run first, so that the timed stages load numba's cache rather
    # than compile (a changed kernel compiles for several seconds).
    warm = f"{args.out}_warmup"
    shutil.rmtree(warm, ignore_errors=True)
    fixed_s = run("warm-up", ["sample", "--experiment", args.experiment, "--out", warm, "--n", "2048"])[0]
    fixed_s += run("warm-up", ["simulate", "--out", warm, "--params", args.params])[0]
    shutil.rmtree(warm, ignore_errors=True)
    shutil.rmtree(args.out, ignore_errors=True)
    sample_s, sample_mb = run("sample", ["sample", "--experiment", args.experiment, "--out", args.out,
                                         "--n", str(args.n)])
    sim_args = ["simulate", "--out", args.out, "--params", args.params, "--engine", args.engine]
    if args.chunk_size:
        sim_args += ["--chunk-size", str(args.chunk_size)]
    sim_s, sim_mb = run("simulate", sim_args)
    peaks = [m for m in (sample_mb, sim_mb) if m is not None]
    print(f"total     {sample_s + sim_s:7.1f} s  peak {max(peaks) if peaks else float('nan'):7.0f} MB"
          f"   ({args.n:,} cases, engine {args.engine})", flush=True)
    kernel_s, threads = bare_kernel_seconds(Path(args.out) / "cases.parquet", mode, post_inflation,
                                            args.kernel_repeats)
    print(f"kernel    {kernel_s:7.1f} s  (inflate_batch, {threads} threads, warm, mode {mode})")
    print(f"ratio     sample / kernel {sample_s / kernel_s:.3f}, simulate / kernel "
          f"{sim_s / kernel_s:.3f}, (sample + simulate) / kernel {(sample_s + sim_s) / kernel_s:.3f}")
    print(f"fixed     {fixed_s:7.1f} s  (the warm-up: both stages on 2,048 cases); "
          f"(sample + simulate - fixed) / kernel {(sample_s + sim_s - fixed_s) / kernel_s:.3f}")


if __name__ == "__main__":
    main()
