# One Orion-class ringsail main opening in three stages (two reefed, then full), the
# reefed openings of docs/reefing.md. Clusters are not modelled: the canopy carries an
# assumed share of the capsule. Every value is an assumption unless a source is named;
# the sizes are those commonly quoted for the CPAS mains and were not checked here against
# a primary table. The reefed model is not validated (no reefed test data in
# data/raw/tests/): its loads are the model's own.
# Field reference: experiments/README.md (section reefing). Each dispersion names its
# source, or says "assumption", in its `reference:` key.
name: ringsail_reefed
description: >-
  One Orion-class 35.4 m ringsail main opening in three stages (two reefed) on a 3,000 kg
  share of a capsule at 3 km and 70 m/s.

parachute:
  type: ringsail
  d0_m: 35.4                       # assumption: 116 ft, the nominal diameter quoted for the CPAS mains
  mass_kg: 110.0                   # assumption
  canopy_mass_fraction:
    dist: uniform
    low: 0.4
    high: 0.6
    reference: "assumption: around the paper's m_c = m_p / 2"

forebody:
  mass_kg: 3000.0                  # assumption: a third of a ~9,000 kg capsule under three mains

deployment:
  altitude_m:
    dist: uniform
    low: 2500.0
    high: 3500.0
    reference: "assumption: main deployment between 2.5 and 3.5 km"
  velocity_m_s:
    dist: truncated_normal
    mu: 70.0
    sigma: 3.5
    low: 59.5
    high: 80.5
    reference: "assumption: 70 m/s under drogues, 5 % (1 sigma), truncated at 3 sigma"
  trajectory_angle_deg: 70.0       # assumption: a steep descent under drogues

coefficients:
  c_r_over_c_d:
    dist: uniform
    low: 0.58
    high: 0.68
    reference: >-
      the ringsail's own fit on the paper's four Table 1 ringsail rows (unreefed):
      metrics/model_form.json types.ringsail.c_r_over_c_d 0.618, 95 % interval 0.580-0.676
      (stage compare); assumption: uniform over that interval, carried to the reefed stages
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

# Two reefed stages, then the full opening. Times from line stretch (the model's t* = 0).
# drag_area_ratio is given (ringsails have no cited reefing-ratio curve here:
# data/coefficients/reefing_ratio.meta.yaml); r_r = sqrt(ratio) (kappa = 1).
reefing:
  time_origin: line_stretch
  stages:
    - drag_area_ratio:
        dist: uniform
        low: 0.05
        high: 0.07
        reference: "assumption: a tight first stage of about 6 % of the full drag area"
      disreef_time_s:
        dist: truncated_normal
        mu: 10.0
        sigma: 0.2
        low: 9.4
        high: 10.6
        reference: "assumption: cutter timing, 10 s nominal, 0.2 s (1 sigma), truncated at 3 sigma"
      skip_probability: 0.05       # assumption: the first stage's line cut at line stretch in 5 % of openings
    - drag_area_ratio:
        dist: uniform
        low: 0.18
        high: 0.26
        reference: "assumption: a second stage of about 22 % of the full drag area"
      disreef_time_s:
        dist: truncated_normal
        mu: 16.0
        sigma: 0.3
        low: 15.1
        high: 16.9
        reference: "assumption: cutter timing, 16 s nominal, 0.3 s (1 sigma), truncated at 3 sigma"
      skip_probability: 0.0
  # The staged drag-area model of the report's cross-check (pipeline/handbook/staged_drag_area.py),
  # one entry per stage (reefed 1, reefed 2, full); all assumptions.
  cross_check:
    fill_constants: [8.0, 8.0, 8.0]
    opening_exponents: [2.0, 1.0, 1.0]
    overinflation: [1.1, 1.1, 1.0]
    overinflation_ramp_s: [0.5, 0.5, 0.0]
    velocity_exponent: 1.0

numerics:
  rtol: 1.0e-8
  atol: 1.0e-10
  t_max: 1.0e4                     # the last disreef comes by t* ~ 120: room for the full opening

sampling:
  method: sobol
  n: 16384                         # 2^14: above the design load's 1705 cases, a power of two for
  seed: 20130011                   # Sobol' balance, and a few minutes of dvc repro for a reefed case
