# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_short
description: sensitive element shorted - output at the rail (FPGA Fig. 9g); gnss0 position
faults:
  - {fault_id: gnss0-short, target: gnss0, quantity: position, mode: short, onset_s: 8.0, duration_s: 6.0}
