# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_null
description: output forced to 0 (ADAHRS Table 3 null output); baro0 pressure
faults:
  - {fault_id: baro0-null, target: baro0, quantity: pressure, mode: null, onset_s: 8.0, duration_s: 6.0}
