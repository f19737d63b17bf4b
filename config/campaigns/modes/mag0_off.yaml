# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_off
description: no samples delivered (PX4 off; ArduPilot failure masks, disable); mag0 mag
faults:
  - {fault_id: mag0-off, target: mag0, quantity: mag, mode: off, onset_s: 8.0, duration_s: 6.0}
