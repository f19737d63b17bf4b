# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_drift
description: ramp u + k (t - t_s), eq. 20 [quantity unit/s] (FPGA eq. 20; ArduPilot SIM_DRIFT_SPEED, baro drift); imu0 accel, magnitude in m/s^2/s
faults:
  - {fault_id: imu0-drift, target: imu0, quantity: accel, mode: drift, magnitude: 0.1, onset_s: 8.0, duration_s: 6.0}
