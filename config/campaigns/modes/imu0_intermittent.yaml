# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_intermittent
description: samples dropped while the intermittency schedule is on (needs periodic or random) (PX4 intermittent); imu0 accel
faults:
  - {fault_id: imu0-intermittent, target: imu0, quantity: accel, mode: intermittent, onset_s: 8.0, duration_s: 6.0, intermittency: periodic, period_s: 1.0, duty: 0.3}
