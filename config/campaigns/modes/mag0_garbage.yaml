# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_garbage
description: uniform random values in +-range_fs x full scale (PX4 garbage); mag0 mag
faults:
  - {fault_id: mag0-garbage, target: mag0, quantity: mag, mode: garbage, params: {range_fs: 0.5}, onset_s: 8.0, duration_s: 6.0}
