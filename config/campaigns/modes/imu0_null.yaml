# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_null
description: output forced to 0 (ADAHRS Table 3 null output); imu0 accel
faults:
  - {fault_id: imu0-null, target: imu0, quantity: accel, mode: null, onset_s: 8.0, duration_s: 6.0}
