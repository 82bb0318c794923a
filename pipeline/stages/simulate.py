"""Stage ``simulate``: DIR/cases.parquet through the model to the Parquet dataset DIR/results/."""

from __future__ import annotations

import argparse
import sys


HELP = "run every case of DIR/cases.parquet through the model (DIR/results/, DIR/histories.parquet)"
DESCRIPTION = HELP + """

Reads DIR/cases.parquet (stage sample) and the `simulate` section of --params (the
model's mode: "continued", the canopy held at full inflation for post_inflation x t_i*
more, so that each case's force runs through its peak; chunk size, band grids, kept
histories), and writes:
  DIR/results/part-NNNNN.parquet  one per chunk: case_id, status, status_reason (""
                                  for an inflated case, else the input and the bound
                                  behind its status), continued_status,
                                  t_inflation (t_i*), fx_max (f_x0, the peak up to full
                                  inflation), fx_peak and t_fx_peak (the whole history's),
                                  the state at inflation and at the end, the step counts,
                                  and in SI units peak_force_N (the whole history's peak
                                  times the case's model-form factor), peak_force_model_N
                                  (the model's own), peak_force_inflation_N,
                                  force_at_inflation_N, inflation_time_s (with model form)
                                  and inflation_time_model_s, time_of_peak_s,
                                  inflation_distance_m, velocity_at_inflation_m_s,
                                  model_form_factor (units in the Parquet schema)
  DIR/results/_part-NNNNN.json    per chunk, after its parts: their size, CRC-32, rows
                                  and case ids
  DIR/results/_manifest.json      written last: chunks, status counts, the plan, the
                                  records of every part and of histories.parquet
  DIR/bands/part-NNNNN.npz        force-history histograms of every case (stage envelope)
  DIR/histories.parquet           histories of the highest-load cases and a random sample
A run that is killed or interrupted (Ctrl-C: exit status 130) resumes from its finished
chunks when started again; a damaged part (truncated, another size, rows or case ids
than its record, or with --verify another hash) is computed again, said in one line.
A full disk, a read-only or vanished folder stops the run in one line (exit status 2),
leaving nothing half-written. Results are the same for any thread count, chunk size and
engine, and byte-identical from run to run. Without --seed or simulate.seed, the random
history sample uses the experiment's seed (DIR/experiment.json must exist).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="the experiment's output folder DIR")
    parser.add_argument("--params", default="params.yaml", help="parameters file [params.yaml]")
    parser.add_argument("--chunk-size", type=int, default=None,
                        help="cases per chunk [params simulate.chunk_size]")
    parser.add_argument("--engine", choices=("local", "dask"), default="local",
                        help="local: this process, numba threads; dask: dask.distributed [local]")
    parser.add_argument("--scheduler", default=None,
                        help="address of a running dask scheduler (tcp://host:8786); "
                             "refused in one line if it does not answer in time; without it --engine dask starts a LocalCluster")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of the random history sample [simulate.seed, else the experiment's]")
    parser.add_argument("--verify", action="store_true",
                        help="hash every finished part against its record before keeping it "
                             "(by default only those a complete run did not list)")


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a stage's library only to run it.
    from pipeline.montecarlo.simulate import (
        SimulationInterrupted,
        simulate,
        simulate_stage_settings,
    )

    settings = simulate_stage_settings(args.params, args.out, chunk_size=args.chunk_size,
                                       seed=args.seed)
    try:
        simulate(args.out, settings, engine=args.engine, scheduler=args.scheduler,
                 verify=args.verify)
    except SimulationInterrupted as exc:
        print(exc, file=sys.stderr)
        return exc.exit_code
    return 0
