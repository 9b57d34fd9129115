# Named ns_drake scenarios. Each top-level key is a scenario; `.common` blocks are shared
# through YAML anchors and are not scenarios themselves. Every key is documented in
# ns_drake/scenario.py (types, units, allowed ranges).

.common: &common
  seed: 0
  plant:
    time_step: 0.001
    discrete_contact_approximation: sap
  sensor:
    rate_hz: 4000.0
    # A 6-axis strain-gauge sensor of the ATI Gamma class at 4 kHz: ~0.15 N / 5 mNm RMS.
    noise_std_n: 0.15
    noise_std_nm: 0.005

# The arm moving through a few poses with a probe tool in free space.
station_demo:
  <<: *common
  duration_s: 6.0
  environment:
    kind: none

# A probe on a flat surface through a linear point-contact spring of known stiffness
# (step responses of the control law against its design, tests).
flat_contact:
  <<: *common
  duration_s: 3.0
  plant:
    time_step: 0.001
    discrete_contact_approximation: sap
    contact_model: point
  environment:
    kind: flat
    position_m: [0.60, 0.0, 0.20]
    point_stiffness_n_m: 10000.0
  task:
    approach_gap_m: 0.002

# The paper's contact experiment (Table 1): femur replica on the oversized tibia plateau,
# logo at 20 mm/s, normal force 10-50 N, the paper's gains (PT1 0.04 s, c 10 kN/m, d 1.2,
# T 0.16 s) at 4 kHz. duration_s 0 = the whole task.
contact_logo:
  <<: *common
  duration_s: 0.0
  environment:
    kind: plateau
    position_m: [0.55, 0.0, 0.10]
    contact_modulus_pa: 200000.0
  controller:
    kind: null_space
    rate_hz: 4000.0
    c: 10000.0
    d: 1.2
    T: 0.16
    force_filter_s: 0.04
  task:
    speed_mm_s: 20.0
    pause_s: 0.5
    lead_in_s: 2.0
    force_min_n: 10.0
    force_max_n: 50.0
    approach_gap_m: 0.008
