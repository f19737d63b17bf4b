# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_open
description: sensitive element open - output at level_fs (0) (FPGA Fig. 9f); baro0 pressure
faults:
  - {fault_id: baro0-open, target: baro0, quantity: pressure, mode: open, onset_s: 8.0, duration_s: 6.0}
