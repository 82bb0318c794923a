# Experiments run side by side by `dvc repro` (experiments/<name>.yaml -> outputs/<name>/).
experiments:
  - default
  - dgb_low_altitude
  - ringsail_reefed   # reefed openings (docs/reefing.md); its sobol stage writes no indices (said in its file)

# The paper's parametric study (J. Aircraft, 1974): C_R = 0.77 C_D, B_x = 0.5, B_r = 1,
# Fr = 100, L_s = D_0 and R_p = 0.35 D_0 (x0 = 1.5 / 0.35), r_c(0) = 0.25.
curves:
  k_p_min: 0.05
  k_p_max: 500.0
  n_points: 61
  c_d: 1.1            # subsonic DGB C_D on S_p = 0.5 S_0 (2 x 0.55 nominal)
  c_r_over_c_d: 0.77
  b_x: 0.5
  b_r: 1.0
  froude: 100.0
  x0: 4.285714285714286
  r0: 0.25

# Monte Carlo runs (stage simulate): chunking, force-history bands, kept histories.
simulate:
  chunk_size: 65536           # cases per chunk: one row group of cases.parquet as sample writes it
  mode: continued             # after full inflation hold the canopy at r_c = 1 and go on (paper: stop there)
  post_inflation: 1.0         # the held phase: as long again as the opening, t* to 2 t_i*
  band_points: 121            # grid points on t* and on time [s]
  band_points_normalized: 81  # grid points on t / t_i
  band_bins: 2000             # bins per grid point of the model's bands: accuracy 0.1 % of 2x the model's peak
  # The bands of the force with each case's model-form factor (against design_load_N) are
  # histograms of ln(force) from 1e-3 x the smallest to 2x the largest factored peak of the
  # pilot: each drawn percentile within a factor 1 + this of the sample percentile (0.5 %);
  # one outside that range is NaN ("below/above the binned range"), never an edge.
  band_relative_accuracy: 0.005
  n_highest: 10
  n_random: 40
  history_points: 201

# Variance-based sensitivity (stage sobol): Saltelli base sample, N (d + 2) model runs
# (15,360 for the default's 13 dispersed inputs at n_base 1024). enabled: false switches the
# stage off: it writes {"enabled": false} and the report has no indices.
sobol:
  enabled: true
  n_base: 1024

# Test-data sources (ingest's `source`: table1, or a file stem of data/raw/tests/): those
# that calibrate the model and those held out to validate it only.
testdata:
  calibrate: [table1]
  validate: [pepp_flight_tests, aspire_flight_tests]

# Calibration of C_R / C_D on Table 1 (stage calibrate), as the paper did and by least squares.
calibration:
  parachute_type: disk_gap_band
  anchor_source: table1
  anchor_row: 8                 # low-altitude subsonic DGB point (k_p 0.14, k_t inf, t_i* 10)
  c_d: null                     # null: drag-table value at subsonic_mach on pi (rp_over_d0 D_0)^2 (1.122)
  rp_over_d0: 0.35              # R_p / D_0 of Table 1's groups (the paper's): C_D = C_D0 S_0 / (pi R_p^2)
  subsonic_mach: 0.0
  k_c_over_k_p: 0.5
  b_x: 0.5
  b_r: 1.0
  froude: 100.0
  x0: 4.285714285714286
  r0: 0.25
  bounds: [0.56, 2.5]           # C_R/C_D search range: open above 1/(2 cos theta) = 0.538 (Eq. 9 at
                                # steady state, x0 1.5/0.35); at 0.56 every Table 1 DGB point opens by t* 1e4
  level: 0.95
  profile_method: f             # f (F-based) or lr (likelihood ratio)
  n_bootstrap: 2000
  seed: 19740601
  b_r_trade: [0.5, 0.75, 1.0, 1.5, 2.0, 3.0]
  min_time_tests: 3             # a type with fewer time rows takes C_R/C_D pooled over types (by_type)

# The model at every Table 1 condition (stage compare) and the paper's Figs. 4-6.
compare:
  missing_k_p: 0.09             # extended-skirt rows: k_p of the same-size sea-level DGB drops (rows 9-10); null: skip
  missing_mach: 0.0
  subsonic_mach: 0.0
  k_sigma: 2.0                  # symmetric band factor exp(|mean| + k_sigma std) (comparison.json symmetric_band_factor)
  k_t_split: 10.0
  basis_type: disk_gap_band
  k_p_min: 0.05
  k_p_max: 600.0
  n_k_p: 81
  k_t_min: 0.3
  k_t_max: 2.0e+5
  n_k_t: 81
  fig6_machs: [0.0, 1.5, 2.0, 3.0]
  fig6_type: disk_gap_band
  fig6_k_p_over_k_t: null       # null: median k_p/k_t of DGB rows with finite k_t (0.121)
  min_force_tests: 3            # fewer finite force tests of a type: no design load (metrics/model_form.json)
  reconstruction_bounds: [0.545, 5.0]   # search range of a test's reconstructed C_R/C_D (opens above ~0.538)
  price_of_evidence_max_tests: 30

# The model against the held-out tests (stage validate): each test of role `validate`
# predicted by its own type's calibration and model form, under both schemes, with the
# base experiment's coefficients and numerics; the model's mode and held phase are
# simulate's (simulate.mode, simulate.post_inflation).
validation:
  base_experiment: default      # experiments/default.yaml: its coefficients and numerics
  n: 2048                       # cases per test and scheme (2^11, a Sobol' power of two)
  seed: 19740602
