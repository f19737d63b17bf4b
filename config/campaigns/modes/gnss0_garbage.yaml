# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_garbage
description: uniform random values in +-range_fs x full scale (PX4 garbage); gnss0 position
faults:
  - {fault_id: gnss0-garbage, target: gnss0, quantity: position, mode: garbage, params: {range_fs: 0.5}, onset_s: 8.0, duration_s: 6.0}
