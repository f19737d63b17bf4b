# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_drift
description: ramp u + k (t - t_s), eq. 20 [quantity unit/s] (FPGA eq. 20; ArduPilot SIM_DRIFT_SPEED, baro drift); baro0 pressure, magnitude in Pa/s
faults:
  - {fault_id: baro0-drift, target: baro0, quantity: pressure, mode: drift, magnitude: 5.0, onset_s: 8.0, duration_s: 6.0}
