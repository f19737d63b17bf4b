# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_delayed
description: output delayed by magnitude seconds (zero-order hold) (PX4 delayed; ArduPilot baro delay, SIM_GPS_LAG); gnss0 position, magnitude in s
faults:
  - {fault_id: gnss0-delayed, target: gnss0, quantity: position, mode: delayed, magnitude: 0.6, onset_s: 8.0, duration_s: 6.0}
