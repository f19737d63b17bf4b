# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_short
description: sensitive element shorted - output at the rail (FPGA Fig. 9g); baro0 pressure
faults:
  - {fault_id: baro0-short, target: baro0, quantity: pressure, mode: short, onset_s: 8.0, duration_s: 6.0}
