# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_bus_noise
description: each selected bit flips with the bit-error rate (param ber, else magnitude), eq. 23 on gnss0 line tx (FPGA eq. 23; ArduPilot GPS byte loss (approximately))
faults:
  - {fault_id: gnss0-bus-noise, target: gnss0, layer: communication, mode: noise, params: {line: tx, ber: 0.001}, onset_s: 8.0, duration_s: 6.0}
