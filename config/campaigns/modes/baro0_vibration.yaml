# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: baro0_vibration
description: added sinusoid of amplitude magnitude [quantity unit] (ArduPilot SIM_VIB_FREQ); baro0 pressure, magnitude in Pa
faults:
  - {fault_id: baro0-vibration, target: baro0, quantity: pressure, mode: vibration, magnitude: 10.0, params: {freq_hz: 20.0}, onset_s: 8.0, duration_s: 6.0}
