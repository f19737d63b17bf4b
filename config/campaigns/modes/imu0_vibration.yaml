# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_vibration
description: added sinusoid of amplitude magnitude [quantity unit] (ArduPilot SIM_VIB_FREQ); imu0 accel, magnitude in m/s^2
faults:
  - {fault_id: imu0-vibration, target: imu0, quantity: accel, mode: vibration, magnitude: 2.0, params: {freq_hz: 80.0}, onset_s: 8.0, duration_s: 6.0}
