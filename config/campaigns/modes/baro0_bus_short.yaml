# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_bus_short
description: short circuit - selected bits OR 1, eq. 25 on baro0 line miso (FPGA eq. 25, Fig. 9h)
faults:
  - {fault_id: baro0-bus-short, target: baro0, layer: communication, mode: short, params: {line: miso}, onset_s: 8.0, duration_s: 6.0}
