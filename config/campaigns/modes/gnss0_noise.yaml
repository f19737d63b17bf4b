# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_noise
description: gain on the chain's own noise, eq. 21 (1 = healthy); param std adds white Gaussian noise (FPGA eq. 21; ArduPilot baro/mag/GPS noise); gnss0 position, magnitude in 1
faults:
  - {fault_id: gnss0-noise, target: gnss0, quantity: position, mode: noise, magnitude: 5.0, params: {std: 3.0}, onset_s: 8.0, duration_s: 6.0}
