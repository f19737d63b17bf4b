# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_bus_open
description: open circuit - selected bits AND 0, eq. 24 on gnss0 line tx (FPGA eq. 24, Fig. 9h, Fig. 10)
faults:
  - {fault_id: gnss0-bus-open, target: gnss0, layer: communication, mode: open, params: {line: tx}, onset_s: 8.0, duration_s: 6.0}
