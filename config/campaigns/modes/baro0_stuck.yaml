# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_stuck
description: the last value before the activation is held (PX4 stuck; ArduPilot baro freeze); baro0 pressure
faults:
  - {fault_id: baro0-stuck, target: baro0, quantity: pressure, mode: stuck, onset_s: 8.0, duration_s: 6.0}
