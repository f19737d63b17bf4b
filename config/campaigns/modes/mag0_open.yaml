# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_open
description: sensitive element open - output at level_fs (0) (FPGA Fig. 9f); mag0 mag
faults:
  - {fault_id: mag0-open, target: mag0, quantity: mag, mode: open, onset_s: 8.0, duration_s: 6.0}
