# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_null
description: output forced to 0 (ADAHRS Table 3 null output); gnss0 position
faults:
  - {fault_id: gnss0-null, target: gnss0, quantity: position, mode: null, onset_s: 8.0, duration_s: 6.0}
