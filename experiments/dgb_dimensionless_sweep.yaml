# The paper's first parametric study (Fig. 4): dimensionless inflation time against the
# parachute mass ratio k_p for a system that does not decelerate (k_t infinite), with the
# paper's coefficients. Field reference: experiments/README.md.
name: dgb_dimensionless_sweep
description: >-
  Disk-gap-band, k_t infinite, k_p from 0.05 to 500 (log-uniform), subsonic C_D,
  C_R = 0.77 C_D, B_x = 0.5, B_r = 1, Fr = 100, L_s = D_0, m_c = m_p / 2, r_c(0) = 0.25.

dimensionless:
  k_t: .inf                        # "infinite system mass condition" (the paper)
  k_p:
    dist: log_uniform
    low: 0.05
    high: 500.0
    reference: "spans Table 1's k_p (0.05 to 418) and the paper's Figs. 4-5"
  canopy_mass_fraction: 0.5        # k_c = k_p / 2 (canopy half the parachute mass)
  parachute_type: disk_gap_band    # C_D from the table at a subsonic Mach number, as the
  mach: 0.1                        # low-altitude DGB points the paper fitted C_R to
  c_r_over_c_d: paper              # the paper's 0.77, fitted under its subsonic C_D (this reproduces Fig. 4)
  b_x: 0.5
  b_r: 1.0
  froude: 100.0                    # "Fr = 100 was assumed throughout the analysis"
  x0: 4.285714285714286            # (L_s + R_0) / R_p = (1 + 0.5) / 0.35
  r0: 0.25
  gamma0: 0.0

sampling:
  method: latin_hypercube          # one point in each of n equal-probability strata of k_p
  n: 2048                          # the design load (f_x0's 99.865 %/90 % limit) needs >= 1705
  seed: 1974
