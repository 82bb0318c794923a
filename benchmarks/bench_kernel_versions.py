"""One thread of the kernel on unreefed cases, for comparing two versions of the code.

Usage:  python benchmarks/bench_kernel_versions.py [--n 100000] [--repeat 5] [--mode continued]

Run from the root of each checkout (the one imported is the working directory's), in
turns, e.g. with `farm-bench -n 6 --vs 'sh -c "cd OLD && exec python benchmarks/bench_kernel_versions.py"'
-- sh -c 'cd NEW && exec python benchmarks/bench_kernel_versions.py'`; each run prints
the best of ``--repeat`` passes of ``run_kernel`` over the same dispersed cases
(bench_model.dgb_family, seed 0) on one thread [us a case], which the pairs compare
without the processes' start-up.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba

sys.path.insert(0, str(Path.cwd()))

from benchmarks.bench_model import dgb_family  # noqa: E402
from pipeline.model.api import batch_parameters, run_kernel  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--mode", default="continued")
    args = parser.parse_args()
    params = batch_parameters(dgb_family(args.n), mode=args.mode)
    numba.set_num_threads(1)
    run_kernel(params[:64])  # load the compiled kernel
    best = float("inf")
    for _ in range(args.repeat):
        start = time.perf_counter()
        run_kernel(params)
        best = min(best, time.perf_counter() - start)
    print(f"{Path.cwd().name}: kernel, one thread, {args.n} cases ({args.mode}): "
          f"{1e6 * best / args.n:.3f} us a case (best of {args.repeat})")


if __name__ == "__main__":
    main()
