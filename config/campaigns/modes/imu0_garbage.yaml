# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_garbage
description: uniform random values in +-range_fs x full scale (PX4 garbage); imu0 accel
faults:
  - {fault_id: imu0-garbage, target: imu0, quantity: accel, mode: garbage, params: {range_fs: 0.5}, onset_s: 8.0, duration_s: 6.0}
