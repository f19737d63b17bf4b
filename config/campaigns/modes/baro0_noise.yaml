# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_noise
description: gain on the chain's own noise, eq. 21 (1 = healthy); param std adds white Gaussian noise (FPGA eq. 21; ArduPilot baro/mag/GPS noise); baro0 pressure, magnitude in 1
faults:
  - {fault_id: baro0-noise, target: baro0, quantity: pressure, mode: noise, magnitude: 10.0, params: {std: 5.0}, onset_s: 8.0, duration_s: 6.0}
