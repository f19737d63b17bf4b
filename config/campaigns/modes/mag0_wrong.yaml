# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_wrong
description: plausible wrong value - jump of magnitude plus optional smooth drift rate_per_s (PX4 wrong (GPS jump/drift); ArduPilot GPS glitch, baro glitch); mag0 mag, magnitude in T
faults:
  - {fault_id: mag0-wrong, target: mag0, quantity: mag, mode: wrong, magnitude: 2e-05, params: {rate_per_s: 0.0}, onset_s: 8.0, duration_s: 6.0}
