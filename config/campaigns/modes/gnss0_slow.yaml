# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_slow
description: output rate divided by magnitude (1 sample in magnitude) (PX4 slow; ArduPilot SIM_GPS_RATE); gnss0 position, magnitude in 1
faults:
  - {fault_id: gnss0-slow, target: gnss0, quantity: position, mode: slow, magnitude: 2.0, onset_s: 8.0, duration_s: 6.0}
