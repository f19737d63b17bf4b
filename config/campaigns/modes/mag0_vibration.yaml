# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: mag0_vibration
description: added sinusoid of amplitude magnitude [quantity unit] (ArduPilot SIM_VIB_FREQ); mag0 mag, magnitude in T
faults:
  - {fault_id: mag0-vibration, target: mag0, quantity: mag, mode: vibration, magnitude: 2e-06, params: {freq_hz: 40.0}, onset_s: 8.0, duration_s: 6.0}
