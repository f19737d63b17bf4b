# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_slow
description: output rate divided by magnitude (1 sample in magnitude) (PX4 slow; ArduPilot SIM_GPS_RATE); baro0 pressure, magnitude in 1
faults:
  - {fault_id: baro0-slow, target: baro0, quantity: pressure, mode: slow, magnitude: 4.0, onset_s: 8.0, duration_s: 6.0}
