# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_scale
description: scale factor on the scaled truth, eq. 18 (1 = healthy) (FPGA eq. 18; ArduPilot SIM_ACC1_SCAL, mag scaling); mag0 mag, magnitude in 1
faults:
  - {fault_id: mag0-scale, target: mag0, quantity: mag, mode: scale, magnitude: 1.3, onset_s: 8.0, duration_s: 6.0}
