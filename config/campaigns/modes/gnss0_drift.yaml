# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_drift
description: ramp u + k (t - t_s), eq. 20 [quantity unit/s] (FPGA eq. 20; ArduPilot SIM_DRIFT_SPEED, baro drift); gnss0 position, magnitude in m/s
faults:
  - {fault_id: gnss0-drift, target: gnss0, quantity: position, mode: drift, magnitude: 0.5, onset_s: 8.0, duration_s: 6.0}
