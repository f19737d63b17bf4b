# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_bias
description: constant offset added to the bias term, eq. 19 (FPGA eq. 19; ArduPilot SIM_ACCn_BIAS/SIM_GYRn_BIAS, mag offsets); mag0 mag, magnitude in T
faults:
  - {fault_id: mag0-bias, target: mag0, quantity: mag, mode: bias, magnitude: 1e-05, onset_s: 8.0, duration_s: 6.0}
