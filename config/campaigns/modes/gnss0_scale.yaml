# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_scale
description: scale factor on the scaled truth, eq. 18 (1 = healthy) (FPGA eq. 18; ArduPilot SIM_ACC1_SCAL, mag scaling); gnss0 position, magnitude in 1
faults:
  - {fault_id: gnss0-scale, target: gnss0, quantity: position, mode: scale, magnitude: 1.2, onset_s: 8.0, duration_s: 6.0}
