# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_delayed
description: output delayed by magnitude seconds (zero-order hold) (PX4 delayed; ArduPilot baro delay, SIM_GPS_LAG); mag0 mag, magnitude in s
faults:
  - {fault_id: mag0-delayed, target: mag0, quantity: mag, mode: delayed, magnitude: 0.1, onset_s: 8.0, duration_s: 6.0}
