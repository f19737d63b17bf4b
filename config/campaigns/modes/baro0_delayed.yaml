# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_delayed
description: output delayed by magnitude seconds (zero-order hold) (PX4 delayed; ArduPilot baro delay, SIM_GPS_LAG); baro0 pressure, magnitude in s
faults:
  - {fault_id: baro0-delayed, target: baro0, quantity: pressure, mode: delayed, magnitude: 0.2, onset_s: 8.0, duration_s: 6.0}
