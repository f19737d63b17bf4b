# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_short
description: sensitive element shorted - output at the rail (FPGA Fig. 9g); mag0 mag
faults:
  - {fault_id: mag0-short, target: mag0, quantity: mag, mode: short, onset_s: 8.0, duration_s: 6.0}
