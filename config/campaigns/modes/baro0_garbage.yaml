# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_garbage
description: uniform random values in +-range_fs x full scale (PX4 garbage); baro0 pressure
faults:
  - {fault_id: baro0-garbage, target: baro0, quantity: pressure, mode: garbage, params: {range_fs: 0.5}, onset_s: 8.0, duration_s: 6.0}
