# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_null
description: output forced to 0 (ADAHRS Table 3 null output); mag0 mag
faults:
  - {fault_id: mag0-null, target: mag0, quantity: mag, mode: null, onset_s: 8.0, duration_s: 6.0}
