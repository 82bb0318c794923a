"""The band pass of ``simulate`` against the bare kernel, per case, on one thread.

Usage:  python benchmarks/bench_bands.py [--cases DIR/cases.parquet] [--n 100000]
        [--params params.yaml] [--repeat 5]

On the first --n cases of a cases file (stage ``sample``; by default 100,000 cases of
the default experiment are sampled into a temporary folder), times on one numba thread,
best of --repeat alternating runs: the kernel alone (``run_kernel``, the results only)
and the band pass of a chunk (``run_kernel_bands``: the same results, and every case's
force on the band grids of the params file's ``simulate`` section counted into the band
histograms, through ``BandPass`` as a chunk runs it: every band the stage counts, the
factored ones included where the cases have model-form factors), both in that section's
mode. Prints the time per case of each and the
band pass's extra time per case and over the kernel's. Timings from different machines
or runs are not comparable: compare within one run.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=None)
    parser.add_argument("--n", type=int, default=100_000)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    import numba
    import numpy as np

    from pipeline.model import api
    from pipeline.montecarlo.bands import BandPass, band_grids_from_pilot, new_chunk_counts
    from pipeline.montecarlo.simulate import SimulationSettings
    from pipeline.montecarlo.store import case_count, read_case_columns
    from pipeline.params import load_params, settings_from_params

    settings = settings_from_params(SimulationSettings, load_params(args.params, "simulate"),
                                    "simulate", args.params)
    with tempfile.TemporaryDirectory() as folder:
        cases_path = Path(args.cases) if args.cases else Path(folder) / "cases.parquet"
        if not args.cases:
            subprocess.run([sys.executable, "-m", "pipeline", "sample", "--experiment",
                            "experiments/default.yaml", "--out", folder, "--n", str(args.n)],
                           cwd=ROOT, check=True, capture_output=True)
        n = min(args.n, case_count(cases_path))
        cases = read_case_columns(cases_path, np.arange(n))
        grids = band_grids_from_pilot(cases_path, settings.band_points,
                                      settings.band_points_normalized, settings.band_bins,
                                      settings.mode, settings.post_inflation)
    numba.set_num_threads(1)
    band_pass = BandPass(cases, grids)  # the band pass of a chunk, as simulate runs it

    def run_band_pass(hi: int) -> None:
        band_pass.run(0, hi, new_chunk_counts(grids))

    api.run_kernel(band_pass.params[:64])  # load the compiled functions
    run_band_pass(64)
    best = {"kernel": math.inf, "band pass": math.inf}
    for _ in range(args.repeat):
        for what in best:
            start = time.perf_counter()
            if what == "kernel":
                api.run_kernel(band_pass.params)
            else:
                run_band_pass(n)
            best[what] = min(best[what], time.perf_counter() - start)
    kernel_us, bands_us = (1e6 * best[w] / n for w in ("kernel", "band pass"))
    sizes = [a.size for a in band_pass.axes]
    rows = [c.shape[1] for c in new_chunk_counts(grids)]  # a count per row and case
    n_values = sum(sizes) + (sizes[1] if grids.factored else 0) + rows[2] - sizes[2]
    print(f"{n:,} cases, mode {grids.mode}, band grids of {sum(sizes)} points "
          f"({', '.join(map(str, sizes))}), {grids.band_bins} bins; every band of the stage "
          f"({'with' if grids.factored else 'without'} the factored ones): {n_values} values and "
          f"{sum(rows)} counts a case; one thread")
    print(f"kernel     {kernel_us:6.2f} us/case (run_kernel: the results)")
    print(f"band pass  {bands_us:6.2f} us/case (run_kernel_bands: the results and the band "
          f"histograms)")
    print(f"extra      {bands_us - kernel_us:6.2f} us/case, band pass / kernel "
          f"{bands_us / kernel_us:.2f}")


if __name__ == "__main__":
    main()
