# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_bias
description: constant offset added to the bias term, eq. 19 (FPGA eq. 19; ArduPilot SIM_ACCn_BIAS/SIM_GYRn_BIAS, mag offsets); baro0 pressure, magnitude in Pa
faults:
  - {fault_id: baro0-bias, target: baro0, quantity: pressure, mode: bias, magnitude: 50.0, onset_s: 8.0, duration_s: 6.0}
