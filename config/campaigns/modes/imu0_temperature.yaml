# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: imu0_temperature
description: die temperature ramp [degC/s] from onset, acting through the temperature coefficients (ADAHRS Table 3 temperature fault; FPGA Fig. 8; ArduPilot SIM_IMUT_*); imu0 accel, magnitude in degC/s
faults:
  - {fault_id: imu0-temperature, target: imu0, quantity: , mode: temperature, magnitude: 2.0, params: {max_delta_degc: 25.0}, onset_s: 5.0, duration_s: 0.0}
