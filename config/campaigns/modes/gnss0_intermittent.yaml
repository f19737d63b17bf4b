# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_intermittent
description: samples dropped while the intermittency schedule is on (needs periodic or random) (PX4 intermittent); gnss0 position
faults:
  - {fault_id: gnss0-intermittent, target: gnss0, quantity: position, mode: intermittent, onset_s: 8.0, duration_s: 6.0, intermittency: periodic, period_s: 1.0, duty: 0.3}
