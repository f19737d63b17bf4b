# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_drift
description: ramp u + k (t - t_s), eq. 20 [quantity unit/s] (FPGA eq. 20; ArduPilot SIM_DRIFT_SPEED, baro drift); mag0 mag, magnitude in T/s
faults:
  - {fault_id: mag0-drift, target: mag0, quantity: mag, mode: drift, magnitude: 1e-06, onset_s: 8.0, duration_s: 6.0}
