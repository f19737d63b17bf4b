# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_vibration
description: added sinusoid of amplitude magnitude [quantity unit] (ArduPilot SIM_VIB_FREQ); gnss0 position, magnitude in m
faults:
  - {fault_id: gnss0-vibration, target: gnss0, quantity: position, mode: vibration, magnitude: 0.5, params: {freq_hz: 0.2}, onset_s: 8.0, duration_s: 6.0}
