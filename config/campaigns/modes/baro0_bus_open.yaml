# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_bus_open
description: open circuit - selected bits AND 0, eq. 24 on baro0 line miso (FPGA eq. 24, Fig. 9h, Fig. 10)
faults:
  - {fault_id: baro0-bus-open, target: baro0, layer: communication, mode: open, params: {line: miso}, onset_s: 8.0, duration_s: 6.0}
