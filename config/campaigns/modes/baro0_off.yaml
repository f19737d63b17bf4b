# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_off
description: no samples delivered (PX4 off; ArduPilot failure masks, disable); baro0 pressure
faults:
  - {fault_id: baro0-off, target: baro0, quantity: pressure, mode: off, onset_s: 8.0, duration_s: 6.0}
