# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_open
description: sensitive element open - output at level_fs (0) (FPGA Fig. 9f); gnss0 position
faults:
  - {fault_id: gnss0-open, target: gnss0, quantity: position, mode: open, onset_s: 8.0, duration_s: 6.0}
