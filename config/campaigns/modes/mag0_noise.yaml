# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_noise
description: gain on the chain's own noise, eq. 21 (1 = healthy); param std adds white Gaussian noise (FPGA eq. 21; ArduPilot baro/mag/GPS noise); mag0 mag, magnitude in 1
faults:
  - {fault_id: mag0-noise, target: mag0, quantity: mag, mode: noise, magnitude: 10.0, params: {std: 1e-06}, onset_s: 8.0, duration_s: 6.0}
