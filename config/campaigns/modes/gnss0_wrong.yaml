# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_wrong
description: plausible wrong value - jump of magnitude plus optional smooth drift rate_per_s (PX4 wrong (GPS jump/drift); ArduPilot GPS glitch, baro glitch); gnss0 position, magnitude in m
faults:
  - {fault_id: gnss0-wrong, target: gnss0, quantity: position, mode: wrong, magnitude: 100.0, params: {rate_per_s: 0.0}, onset_s: 8.0, duration_s: 6.0}
