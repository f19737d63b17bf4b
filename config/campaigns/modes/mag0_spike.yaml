# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_spike
description: additive pulse of magnitude on a few samples, eq. 22; a train with train_period_s (FPGA eq. 22, Fig. 9e); mag0 mag, magnitude in T
faults:
  - {fault_id: mag0-spike, target: mag0, quantity: mag, mode: spike, magnitude: 0.0005, params: {samples: 1, train_period_s: 1.0}, onset_s: 8.0, duration_s: 6.0}
