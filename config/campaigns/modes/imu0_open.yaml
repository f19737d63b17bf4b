# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_open
description: sensitive element open - output at level_fs (0) (FPGA Fig. 9f); imu0 accel
faults:
  - {fault_id: imu0-open, target: imu0, quantity: accel, mode: open, onset_s: 8.0, duration_s: 6.0}
