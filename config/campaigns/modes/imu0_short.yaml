# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_short
description: sensitive element shorted - output at the rail (FPGA Fig. 9g); imu0 accel
faults:
  - {fault_id: imu0-short, target: imu0, quantity: accel, mode: short, onset_s: 8.0, duration_s: 6.0}
