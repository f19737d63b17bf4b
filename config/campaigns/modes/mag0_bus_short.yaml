# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_bus_short
description: short circuit - selected bits OR 1, eq. 25 on mag0 line sda (FPGA eq. 25, Fig. 9h)
faults:
  - {fault_id: mag0-bus-short, target: mag0, layer: communication, mode: short, params: {line: sda}, onset_s: 8.0, duration_s: 6.0}
