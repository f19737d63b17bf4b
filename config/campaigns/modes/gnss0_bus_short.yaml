# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_bus_short
description: short circuit - selected bits OR 1, eq. 25 on gnss0 line tx (FPGA eq. 25, Fig. 9h)
faults:
  - {fault_id: gnss0-bus-short, target: gnss0, layer: communication, mode: short, params: {line: tx}, onset_s: 8.0, duration_s: 6.0}
