# Boundary search: at which accelerometer bias does the closed loop go from absorbed to degraded,
# failsafe and crash, at two onsets? imu0 x-axis bias 0..12 m/s^2, bisection to 0.4 m/s^2.
# Short flights (12 s, onset at 4 s or 8 s, no fault-free twin) so the example runs in minutes on
# 2 shared cores; lengthen duration_s for flights that play out longer after the onset.
#   bin/hil sweep config/sweeps/boundary_accel_bias.yaml     # -> runs/sweeps/boundary_accel_bias/boundary.png
name: boundary_accel_bias
description: imu0 accel x bias 0..12 m/s^2 at onsets 4 s and 8 s, closed-loop hover, bisection to 0.4 m/s^2
base: ../campaigns/sweep_closed_loop.yaml
seed: 20261218
seed_policy: common   # the same sensor noise at every magnitude: the class changes with the bias only
strategy: boundary
boundary:
  parameter: faults.0.magnitude
  range: [0.0, 12.0]
  initial: 4
  tolerance: 0.4
  onset: {path: faults.0.onset_s, values: [4.0, 8.0]}
  max_runs: 80
parameters:
  duration_s: [12.0]
  dut.twin: [false]   # the class needs no twin: failsafe and crash are the DUT's and the truth's events
