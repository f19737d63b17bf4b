# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_spike
description: additive pulse of magnitude on a few samples, eq. 22; a train with train_period_s (FPGA eq. 22, Fig. 9e); gnss0 position, magnitude in m
faults:
  - {fault_id: gnss0-spike, target: gnss0, quantity: position, mode: spike, magnitude: 50.0, params: {samples: 1, train_period_s: 2.0}, onset_s: 8.0, duration_s: 6.0}
