# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_delayed
description: output delayed by magnitude seconds (zero-order hold) (PX4 delayed; ArduPilot baro delay, SIM_GPS_LAG); imu0 accel, magnitude in s
faults:
  - {fault_id: imu0-delayed, target: imu0, quantity: accel, mode: delayed, magnitude: 0.05, onset_s: 8.0, duration_s: 6.0}
