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

# A probe on a flat compliant contact (tests, step responses).
flat_contact:
  <<: *common
  duration_s: 3.0
  environment:
    kind: flat
    position_m: [0.60, 0.0, 0.20]
