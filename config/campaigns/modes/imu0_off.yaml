# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_off
description: no samples delivered (PX4 off; ArduPilot failure masks, disable); imu0 accel
faults:
  - {fault_id: imu0-off, target: imu0, quantity: accel, mode: off, onset_s: 8.0, duration_s: 6.0}
