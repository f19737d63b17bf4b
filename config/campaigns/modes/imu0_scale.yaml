# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_scale
description: scale factor on the scaled truth, eq. 18 (1 = healthy) (FPGA eq. 18; ArduPilot SIM_ACC1_SCAL, mag scaling); imu0 accel, magnitude in 1
faults:
  - {fault_id: imu0-scale, target: imu0, quantity: accel, mode: scale, magnitude: 1.5, onset_s: 8.0, duration_s: 6.0}
