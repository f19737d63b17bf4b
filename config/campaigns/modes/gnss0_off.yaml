# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_off
description: no samples delivered (PX4 off; ArduPilot failure masks, disable); gnss0 position
faults:
  - {fault_id: gnss0-off, target: gnss0, quantity: position, mode: off, onset_s: 8.0, duration_s: 6.0}
