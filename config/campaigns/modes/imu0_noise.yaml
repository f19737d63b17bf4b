# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_noise
description: gain on the chain's own noise, eq. 21 (1 = healthy); param std adds white Gaussian noise (FPGA eq. 21; ArduPilot baro/mag/GPS noise); imu0 accel, magnitude in 1
faults:
  - {fault_id: imu0-noise, target: imu0, quantity: accel, mode: noise, magnitude: 10.0, params: {std: 0.3}, onset_s: 8.0, duration_s: 6.0}
