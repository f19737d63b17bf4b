# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_stuck
description: the last value before the activation is held (PX4 stuck; ArduPilot baro freeze); mag0 mag
faults:
  - {fault_id: mag0-stuck, target: mag0, quantity: mag, mode: stuck, onset_s: 8.0, duration_s: 6.0}
