# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_bias
description: constant offset added to the bias term, eq. 19 (FPGA eq. 19; ArduPilot SIM_ACCn_BIAS/SIM_GYRn_BIAS, mag offsets); imu0 accel, magnitude in m/s^2
faults:
  - {fault_id: imu0-bias, target: imu0, quantity: accel, mode: bias, magnitude: 0.5, onset_s: 8.0, duration_s: 6.0}
