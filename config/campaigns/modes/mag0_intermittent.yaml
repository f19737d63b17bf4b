# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_intermittent
description: samples dropped while the intermittency schedule is on (needs periodic or random) (PX4 intermittent); mag0 mag
faults:
  - {fault_id: mag0-intermittent, target: mag0, quantity: mag, mode: intermittent, onset_s: 8.0, duration_s: 6.0, intermittency: periodic, period_s: 1.0, duty: 0.3}
