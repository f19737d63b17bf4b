# ADAHRS-style sensitivity (Brandl et al., sensitivity analysis by simulated noise and fault injection):
# accelerometer noise std and accelerometer bias on imu0, one at a time (linked paths: noise levels with
# no bias, then bias levels with no noise), 20 s closed-loop hover each: 7 runs.
#   bin/hil sweep config/sweeps/adahrs_sensitivity.yaml      # into runs/sweeps/adahrs_sensitivity
#   bin/hil report runs/sweeps/adahrs_sensitivity    # -> runs/sweeps/adahrs_sensitivity/report/sensitivity.png
name: adahrs_sensitivity
description: imu0 accel noise std 0..6 m/s^2 and x bias 0..2 m/s^2, one at a time, closed-loop hover
base: ../campaigns/adahrs_sensitivity.yaml
seed: 20260101
strategy: grid
seed_policy: common          # the same sensor noise draws at every level: the curves show the level, not the seed
parameters:
  faults[fault_id=accel-noise].params.std,faults[fault_id=accel-bias].magnitude:
    - [0.0, 0.0]
    - [1.0, 0.0]
    - [3.0, 0.0]
    - [6.0, 0.0]
    - [0.0, 0.5]
    - [0.0, 1.0]
    - [0.0, 2.0]
