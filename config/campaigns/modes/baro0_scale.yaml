# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_scale
description: scale factor on the scaled truth, eq. 18 (1 = healthy) (FPGA eq. 18; ArduPilot SIM_ACC1_SCAL, mag scaling); baro0 pressure, magnitude in 1
faults:
  - {fault_id: baro0-scale, target: baro0, quantity: pressure, mode: scale, magnitude: 1.002, onset_s: 8.0, duration_s: 6.0}
