# A low-altitude subsonic disk-gap-band deployment like Table 1, row 11 of the paper: the
# 12.19 m (40 ft) DGB of Murrow & Eckstrom ("Performance of Disk-Gap-Band, Ringsail, and
# Cross Parachutes at Low Earth Altitudes", J. Spacecraft 8(4), 1971) at 3.2 km and
# M 0.35, k_t = 0.55, k_p = 0.05, f_x0 = 0.097. The opposite regime to the default
# experiment: a light system that decelerates strongly during inflation (small k_t), so
# the peak force comes well before full inflation.
# Field reference: experiments/README.md. Each dispersion names its source, or says
# "assumption", in its `reference:` key (data, kept by `dvc exp run -S` and printed in the
# report's inputs table).
name: dgb_low_altitude
description: >-
  12.19 m disk-gap-band deployed at 3.2 km and Mach 0.35 (Table 1, row 11 of the paper),
  with deployment, atmosphere, coefficient and mass dispersions.

parachute:
  type: disk_gap_band
  d0_m: 12.19
  # Masses from Table 1's mass ratios at the nominal point: R_p = 0.35 D_0 = 4.2665 m,
  # rho(3.2 km) = 0.8907 kg/m^3 (US 1976), so rho (4/3) pi R_p^3 = 289.8 kg and
  #   m_p = 0.05 x 289.8 = 14.5 kg (the same 40 ft DGB as the default experiment's 14.1 kg),
  #   m_p + m_f = 0.55 x 289.8 = 159.4 kg,  m_f = 144.9 kg.
  mass_kg:
    dist: truncated_normal
    mu: 14.5
    sigma: 0.44
    low: 13.2
    high: 15.8
    reference: "assumption: 3 % (1 sigma) on the parachute's weight"
  canopy_mass_fraction:
    dist: uniform
    low: 0.4
    high: 0.6
    reference: "assumption: around the paper's m_c = m_p / 2"
  rp_over_d0:
    dist: truncated_normal
    mu: 0.35
    sigma: 0.0105
    low: 0.3185
    high: 0.3815
    reference: >-
      assumption: around the paper's R_p = 0.35 D_0, which it took "where the inflated shape
      is unknown" (no measured inflated-to-nominal diameter ratio of this canopy was found to
      cite); 3 % (1 sigma), truncated at 3 sigma. The load moves about +10 % per +5 % of
      R_p / D_0 (the end point of the opening): a dispersion, not a constant

forebody:
  mass_kg: 144.9                   # see the masses above

deployment:
  altitude_m:
    dist: truncated_normal
    mu: 3200.0
    sigma: 300.0
    low: 2300.0
    high: 4100.0
    reference: "assumption: 300 m (1 sigma) release-altitude dispersion of a balloon or aircraft drop, truncated at 3 sigma"
  mach:
    dist: truncated_normal
    mu: 0.35
    sigma: 0.02
    low: 0.29
    high: 0.41
    reference: "assumption: 0.02 (1 sigma) in deployment Mach number, truncated at 3 sigma"
  trajectory_angle_deg: 0.0
  density_factor:
    dist: truncated_normal
    mu: 1.0
    sigma: 0.02
    low: 0.94
    high: 1.06
    reference: >-
      2 % (1 sigma) day-to-day density variability near 3 km (U.S. Standard Atmosphere
      Supplements, 1966: the mid-latitude spread is 2-3 % below 10 km)

coefficients:
  c_d_factor:
    dist: truncated_normal
    mu: 1.0
    sigma: 0.10
    low: 0.7
    high: 1.3
    reference: >-
      relative uncertainty of the subsonic DGB C_D: 0.10 (data/coefficients/drag_coefficients.csv:
      the 0.53-0.58 range of Maydew et al., AGARD-AG-319), truncated at 3 sigma
  c_r_over_c_d: calibration        # under scheme reconstruction (below) drawn per case from the
                                   # type's reconstructed tests; under residual_factor the type's
                                   # own fit (metrics/model_form.json types.<type>.c_r_over_c_d,
                                   # under C_D(Mach)); a missing file is refused
  b_x:
    dist: uniform
    low: 0.25
    high: 1.0
    reference: "the paper's B_x = 0.5; assumption: spread over 0.25-1"
  b_r:
    dist: uniform
    low: 0.5
    high: 2.0
    reference: "the paper's B_r = 1; assumption: spread over 0.5-2"
  r0:
    dist: triangular
    low: 0.2
    mode: 0.25
    high: 0.3
    reference: "the paper's r_c(0) = 0.25; assumption: +-0.05"

# Model form (experiments/README.md, model_form): the field's reconstruction. Each of the
# type's calibrating tests was reconstructed (the C_R / C_D that reproduces its inflation
# time, then the force factor that reproduces its peak load: metrics/model_form.json), and
# every case draws its (ln C_R/C_D, ln force factor) from their predictive multivariate
# Student-t. c_d_factor, b_x, b_r, r0 and rp_over_d0 are then held at the values the
# reconstruction used: their dispersions above are not used (the reconstructed scatter
# contains their effect; counted once). `scheme: residual_factor` keeps them and applies a
# factor from the residuals ln(model / test) instead, for comparison.
model_form:
  scheme: reconstruction
  parachute_type: disk_gap_band
  source: metrics/model_form.json

numerics:
  rtol: 1.0e-8
  atol: 1.0e-10
  t_max: 1.0e4

sampling:
  method: sobol
  n: 32768
  seed: 19710401
