# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_bus_open
description: open circuit - selected bits AND 0, eq. 24 on mag0 line sda (FPGA eq. 24, Fig. 9h, Fig. 10)
faults:
  - {fault_id: mag0-bus-open, target: mag0, layer: communication, mode: open, params: {line: sda}, onset_s: 8.0, duration_s: 6.0}
