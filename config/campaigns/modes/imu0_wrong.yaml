# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_wrong
description: plausible wrong value - jump of magnitude plus optional smooth drift rate_per_s (PX4 wrong (GPS jump/drift); ArduPilot GPS glitch, baro glitch); imu0 accel, magnitude in m/s^2
faults:
  - {fault_id: imu0-wrong, target: imu0, quantity: accel, mode: wrong, magnitude: 3.0, params: {rate_per_s: 0.0}, onset_s: 8.0, duration_s: 6.0}
