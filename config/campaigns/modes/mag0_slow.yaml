# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_slow
description: output rate divided by magnitude (1 sample in magnitude) (PX4 slow; ArduPilot SIM_GPS_RATE); mag0 mag, magnitude in 1
faults:
  - {fault_id: mag0-slow, target: mag0, quantity: mag, mode: slow, magnitude: 4.0, onset_s: 8.0, duration_s: 6.0}
