"""The envelope stage against the simulation it summarises: envelope time / simulate time
on the same cases (the target: at most 0.2 on 2,000,000 cases).

Usage:  python benchmarks/bench_envelope.py [--n 2097152] [--experiment experiments/default.yaml]
        [--out /tmp/bench_envelope]

Runs ``sample`` (untimed), then ``simulate`` and ``envelope`` on its cases, each as its own
process as ``dvc repro`` runs them, and prints each stage's wall time and CPU time
(user + system of the process and its threads), then the two ratios envelope / simulate.
The CPU-time ratio is the one to read on a shared machine (another process's load
stretches both walls, not by the same factor); name the CPU (``lscpu``) beside it.
Timings from different machines or runs are not comparable: compare within one run.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def stage(label: str, args: list[str]) -> tuple[float, float]:
    """Run ``python -m pipeline ARGS``; returns (wall [s], CPU [s]) and prints them."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pipeline", *args], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        sys.stderr.write(proc.stdout + proc.stderr)
        raise SystemExit(f"{label} failed ({proc.returncode})")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    warnings = [line for line in proc.stderr.splitlines() if "Warning" in line]
    print(f"{label:9s} wall {wall:7.1f} s  cpu {cpu:7.1f} s  warnings {len(warnings)}", flush=True)
    for line in warnings:
        print(f"          {line}")
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2_097_152)
    parser.add_argument("--experiment", default="experiments/default.yaml")
    parser.add_argument("--out", default="/tmp/bench_envelope")
    args = parser.parse_args()
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    stage("sample", ["sample", "--experiment", args.experiment, "--out", str(out), "--n", str(args.n),
                     "--calibration", "metrics/calibration.json", "--comparison", "metrics/comparison.json",
                     "--model-form", "metrics/model_form.json"])
    simulate = stage("simulate", ["simulate", "--out", str(out), "--params", "params.yaml"])
    envelope = stage("envelope", ["envelope", "--out", str(out)])
    print(f"envelope / simulate on {args.n} cases: wall {envelope[0] / simulate[0]:.3f}, "
          f"cpu {envelope[1] / simulate[1]:.3f} (target <= 0.2)")


if __name__ == "__main__":
    main()
