# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_stuck
description: the last value before the activation is held (PX4 stuck; ArduPilot baro freeze); gnss0 position
faults:
  - {fault_id: gnss0-stuck, target: gnss0, quantity: position, mode: stuck, onset_s: 8.0, duration_s: 6.0}
