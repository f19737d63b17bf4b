# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_bus_open
description: open circuit - selected bits AND 0, eq. 24 on imu0 line miso (FPGA eq. 24, Fig. 9h, Fig. 10)
faults:
  - {fault_id: imu0-bus-open, target: imu0, layer: communication, mode: open, params: {line: miso}, onset_s: 8.0, duration_s: 6.0}
