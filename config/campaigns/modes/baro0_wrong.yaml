# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_wrong
description: plausible wrong value - jump of magnitude plus optional smooth drift rate_per_s (PX4 wrong (GPS jump/drift); ArduPilot GPS glitch, baro glitch); baro0 pressure, magnitude in Pa
faults:
  - {fault_id: baro0-wrong, target: baro0, quantity: pressure, mode: wrong, magnitude: 120.0, params: {rate_per_s: 0.0}, onset_s: 8.0, duration_s: 6.0}
