# Accelerometer bias on x during the default hover: magnitude x onset, two noise seeds per point
# (5 x 3 x 2 = 30 runs). `hil sweep config/sweeps/accel_bias_grid.yaml`
name: accel_bias_grid
description: imu0 accel bias (eq. 19), magnitude 0.1..2 m/s^2, onset 4..8 s, 6 s long
base: ../campaigns/modes/imu0_bias.yaml
seed: 20250601
strategy: grid
replicates: 2
parameters:
  faults[fault_id=imu0-bias].magnitude: [0.1, 0.25, 0.5, 1.0, 2.0]
  faults[fault_id=imu0-bias].onset_s: {linspace: [4.0, 8.0, 3]}
