# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_bias
description: constant offset added to the bias term, eq. 19 (FPGA eq. 19; ArduPilot SIM_ACCn_BIAS/SIM_GYRn_BIAS, mag offsets); gnss0 position, magnitude in m
faults:
  - {fault_id: gnss0-bias, target: gnss0, quantity: position, mode: bias, magnitude: 5.0, onset_s: 8.0, duration_s: 6.0}
