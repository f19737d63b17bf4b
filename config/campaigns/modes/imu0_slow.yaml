# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_slow
description: output rate divided by magnitude (1 sample in magnitude) (PX4 slow; ArduPilot SIM_GPS_RATE); imu0 accel, magnitude in 1
faults:
  - {fault_id: imu0-slow, target: imu0, quantity: accel, mode: slow, magnitude: 4.0, onset_s: 8.0, duration_s: 6.0}
