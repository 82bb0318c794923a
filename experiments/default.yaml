# A high-altitude supersonic disk-gap-band deployment like Table 1, row 2 of the paper:
# the 12.19 m (40 ft) DGB of Whitlock & Bendura (NASA TN D-5296, 1969; the flight itself is
# Preisser & Eckstrom, NASA TM X-1575, 1968: "deployed at a Mach number of 1.91 and a
# dynamic pressure of 11.6 lb/ft^2"), at 42.7 km, M 1.91, k_p = 16, k_t = 134.
# Field reference: experiments/README.md. Each dispersion names its source, or says
# "assumption", in its `reference:` key (data, kept by `dvc exp run -S` and printed in the
# report's inputs table).
name: default
description: >-
  12.19 m disk-gap-band deployed at 42.7 km and Mach 1.91 (Table 1, row 2 of the paper),
  with deployment, atmosphere, coefficient and mass dispersions.

parachute:
  type: disk_gap_band
  d0_m: 12.19                      # 40 ft nominal diameter (Table 1)
  # Masses from Table 1's mass ratios, k = 3 m / (4 rho pi R_p^3), at the nominal point:
  # R_p = 0.35 D_0 = 4.2665 m (the paper's conversion), rho(42.7 km) = 2.7114e-3 kg/m^3
  # (US 1976), so rho (4/3) pi R_p^3 = 0.8821 kg and
  #   m_p = 16 x 0.8821 = 14.1 kg,   m_p + m_f = 134 x 0.8821 = 118.2 kg,  m_f = 104.1 kg.
  mass_kg:
    dist: truncated_normal
    mu: 14.1
    sigma: 0.42
    low: 12.8
    high: 15.4
    reference: "assumption: 3 % (1 sigma) on the parachute's weight, which the paper names as an error source of Table 1"
  canopy_mass_fraction:
    dist: uniform
    low: 0.4
    high: 0.6
    reference: "assumption: around the paper's m_c = m_p / 2"
  # line_length_m: default D_0 (the paper's L_s = D_0)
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
  mass_kg: 104.1                   # see the masses above (a weighed payload: not dispersed)

deployment:
  altitude_m:
    dist: truncated_normal
    mu: 42700.0
    sigma: 1000.0
    low: 39700.0
    high: 45700.0
    reference: "assumption: 1 km (1 sigma) trajectory dispersion of a rocket-boosted test vehicle, truncated at 3 sigma"
  mach:
    dist: truncated_normal
    mu: 1.91
    sigma: 0.05
    low: 1.76
    high: 2.06
    reference: "assumption: 0.05 (1 sigma) in deployment Mach number (trajectory and trigger timing), truncated at 3 sigma"
  trajectory_angle_deg: 0.0        # the paper's gamma(0) = 0; Froude effects are negligible
                                   # for the tests of Table 1 (the paper), Fr = 95 here
  density_factor:
    dist: truncated_normal
    mu: 1.0
    sigma: 0.05
    low: 0.85
    high: 1.15
    reference: >-
      5 % (1 sigma) at 40 km: day-to-day and seasonal density variability of the order given
      by the U.S. Standard Atmosphere Supplements, 1966; the flight's own q = 11.6 lb/ft^2
      (Preisser & Eckstrom, NASA TM X-1575, 1968) means a density 8 % above US 1976 at
      42.7 km and M 1.91, 1.6 sigma here

coefficients:
  c_d_factor:
    dist: truncated_normal
    mu: 1.0
    sigma: 0.14
    low: 0.58
    high: 1.42
    reference: >-
      relative uncertainty of the DGB C_D table at M 1.91: 0.144 (1 sigma),
      data/coefficients/drag_coefficients.csv (Eckstrom & Preisser, NASA TM X-1451, at
      M 1.56, 0.12; the supersonic rows, 0.15); truncated at 3 sigma
  c_r_over_c_d: calibration        # under scheme reconstruction (below) drawn per case from the
                                   # type's reconstructed tests; under residual_factor the type's
                                   # own fit (metrics/model_form.json types.<type>.c_r_over_c_d,
                                   # under C_D(Mach)); a missing file is refused
  b_x:
    dist: uniform
    low: 0.25
    high: 1.0
    reference: >-
      the paper: B_x = 1 (Ibrahim's hemispherical shell in potential flow) halved for
      porosity to 0.5; assumption: spread over 0.25-1
  b_r:
    dist: uniform
    low: 0.5
    high: 2.0
    reference: >-
      the paper: B_r = 2 for an imporous canopy is "little more than a guess", halved to 1;
      assumption: spread over 0.5-2
  r0:
    dist: triangular
    low: 0.2
    mode: 0.25
    high: 0.3
    reference: >-
      the paper: r_c = 0.25 "typical of the projected radius at bag strip" of the DGB tests;
      assumption: +-0.05

# assumption: a higher-energy boost trajectory reaches the deployment point both higher
# and faster; rho is the correlation of the normal scores (rank correlation 0.48).
correlations:
  - [deployment.altitude_m, deployment.mach, 0.5]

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
  n: 262144                        # 2^18 (Sobol' balance needs a power of two): the design load
  seed: 19740101                   # at N/4, N/2 and N then agrees within 0.5 % (2^15 cases: 12 %,
                                   # too short for the heavy-tailed force factor)
