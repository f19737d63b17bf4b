# A seeded random sample (200 runs) of accelerometer bias faults on the default hover under gusty
# wind, on two multirotors: magnitude, onset, duration, axis, gust level and vehicle drawn per run.
# Growing `samples` keeps the first runs (and their finished bags) as they are.
name: random_accel_faults
description: random imu0 accel bias faults, gusts 0..1.5 m/s, quad and hexa
base: ../campaigns/modes/imu0_bias.yaml
seed: 9
strategy: random
samples: 200
parameters:
  faults[fault_id=imu0-bias].magnitude: {uniform: [0.05, 2.0], round: 3}
  faults[fault_id=imu0-bias].onset_s: {uniform: [4.0, 12.0], round: 2}
  faults[fault_id=imu0-bias].duration_s: {loguniform: [0.5, 6.0], round: 2}
  faults[fault_id=imu0-bias].axes: {choice: [x, y, z]}
  wind.gust_std_mps: {uniform: [0.0, 1.5], round: 2}
  vehicle: {choice: [quad_x_f450, hexa_x]}
