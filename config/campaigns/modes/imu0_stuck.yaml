# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_stuck
description: the last value before the activation is held (PX4 stuck; ArduPilot baro freeze); imu0 accel
faults:
  - {fault_id: imu0-stuck, target: imu0, quantity: accel, mode: stuck, onset_s: 8.0, duration_s: 6.0}
