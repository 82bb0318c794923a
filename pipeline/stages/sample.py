"""Stage ``sample``: an experiment file to a table of model cases (cases.parquet)."""

from __future__ import annotations

import argparse


HELP = "sample an experiment's dispersions into model cases (DIR/cases.parquet, DIR/experiment.json)"
DESCRIPTION = HELP + """

Reads --experiment (experiments/*.yaml; field reference in experiments/README.md);
--model-form (the compare stage's per-type evidence, metrics/model_form.json) when the
experiment has a model_form section: with scheme reconstruction (the default) each case
draws its C_R / C_D and force factor from the type's reconstructed multivariate
Student-t, and c_d_factor, B_x, B_r, r0 and R_p / D_0 are held at the reconstruction's
values (the experiment's dispersions of them are not used: said in one line and in
experiment.json); with scheme residual_factor each case draws a force and a time factor
from the type's residuals, C_R / C_D from the type's own calibration; a type without
enough evidence gets no factor (columns 1.0) and the reason; a type absent from the file
is refused. --calibration (the fit of the experiment's C_D rule) when the experiment says
c_r_over_c_d: calibration and no model form gives it: a missing file is refused, naming
the calibrate stage; `c_r_over_c_d: paper` takes the paper's 0.77 (fitted under the
subsonic C_D) by name. --comparison (compare's metrics): the calibrating tests' input
ranges, against which every case is flagged outside_data_range / outside_data_inputs (a
missing file is refused, naming the compare stage).
Validates the whole experiment first: a malformed one writes nothing and exits 2 (every
missing required field named in one line). Any n >= 1 is sampled: an n below the cases
the design load needs (its 99.865 %/90 % order-statistic limit: 1705) is a quick study,
noted in experiment.json's notes, and the envelope then gives no design load. A Sobol' n
that is not a power of two is sampled with a warning, kept in experiment.json's notes.

Writes, atomically:
  DIR/cases.parquet   one row per case: case_id (0..n-1), every sampled input in its unit
                      (altitude_m, mach, forebody_mass_kg, ...), the derived quantities
                      (velocity_m_s, density_kg_m3, sound_speed_m_s, dynamic_pressure_Pa,
                      rp_m, sp_m2, ...), the model's inputs (k_t, k_p, k_c, c_d, c_r, b_x,
                      b_r, froude, x0, r0, gamma0), model_form_force_factor and
                      model_form_time_factor (with model_form; the reconstruction's
                      model_form_c_r_score, model_form_force_score and
                      model_form_chi2_weight too), outside_data_range and
                      outside_data_inputs, and rtol, atol, t_max; with a reefing
                      section (docs/reefing.md) per stage i the kernel's reef_radius_i and
                      disreef_t_star_i (i = 1..3) and reefed_i_drag_area_ratio,
                      reefed_i_disreef_time_s (as drawn), reefed_i_skipped; units and the
                      resolved experiment (JSON) in the Parquet metadata; row groups of
                      65,536 cases. A reefed experiment whose t_max leaves no room after
                      the latest last disreef for the full opening is refused.
  DIR/experiment.json the resolved experiment: every default filled in, the calibration
                      values used, the model form (model_form: applied, scheme,
                      parachute_type, design_load_available, design_load_reason, the
                      distribution and its df, the held coefficients), the test-data
                      ranges (data_domain), notes; the reefing section as written.
The same experiment, n and seed give the same file.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--experiment", required=True, help="experiment YAML file")
    parser.add_argument("--out", required=True, help="output folder DIR")
    parser.add_argument("--n", type=int, default=None, help="number of cases [the experiment's sampling.n]")
    parser.add_argument("--seed", type=int, default=None, help="seed [the experiment's sampling.seed]")
    parser.add_argument(
        "--calibration", default=None,
        help="calibration JSON for c_r_over_c_d: calibration [metrics/calibration.json]",
    )
    parser.add_argument(
        "--comparison", default=None,
        help="comparison metrics JSON: the test-data ranges [metrics/comparison.json]",
    )
    parser.add_argument(
        "--model-form", default=None, dest="model_form",
        help="per-type model-form evidence JSON (from compare) [metrics/model_form.json]",
    )


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a stage's library only to run it.
    from pipeline.experiments.sampling import run_sample
    from pipeline.stages import CALIBRATION_METRICS, COMPARISON_METRICS, MODEL_FORM_METRICS

    calibration = CALIBRATION_METRICS if args.calibration is None else args.calibration
    comparison = COMPARISON_METRICS if args.comparison is None else args.comparison
    model_form = MODEL_FORM_METRICS if args.model_form is None else args.model_form
    print(run_sample(args.experiment, args.out, calibration, n=args.n, seed=args.seed,
                     comparison_path=comparison, model_form_path=model_form))
    return 0
