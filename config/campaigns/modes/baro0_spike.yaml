# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_spike
description: additive pulse of magnitude on a few samples, eq. 22; a train with train_period_s (FPGA eq. 22, Fig. 9e); baro0 pressure, magnitude in Pa
faults:
  - {fault_id: baro0-spike, target: baro0, quantity: pressure, mode: spike, magnitude: 2000.0, params: {samples: 1, train_period_s: 1.0}, onset_s: 8.0, duration_s: 6.0}
