# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_spike
description: additive pulse of magnitude on a few samples, eq. 22; a train with train_period_s (FPGA eq. 22, Fig. 9e); imu0 accel, magnitude in m/s^2
faults:
  - {fault_id: imu0-spike, target: imu0, quantity: accel, mode: spike, magnitude: 100.0, params: {samples: 2, train_period_s: 1.0}, onset_s: 8.0, duration_s: 6.0}
