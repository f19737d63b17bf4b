# Base of the ADAHRS-style sensitivity sweep (config/sweeps/adahrs_sensitivity.yaml): the default hover
# flown closed loop by the reference autopilot, with an accelerometer noise and an accelerometer bias on
# imu0 from 6 s to the end, both healthy as shipped (std 0, bias 0); the sweep sets their levels.
base: default.yaml
name: adahrs_sensitivity
description: >-
  20 s closed-loop hover; imu0 accel white noise (params.std, m/s^2) and x-axis accel bias (magnitude,
  m/s^2) from 6 s on, healthy as shipped: the levels come from the sensitivity sweep.
duration_s: 20.0
dut: {name: reference, twin: false}   # errors are against truth; no fault-free twin needed (half the time)
faults:
  - {fault_id: accel-noise, target: imu0, quantity: accel, mode: noise, magnitude: 1.0,
     params: {std: 0.0}, onset_s: 6.0, duration_s: 0.0}
  - {fault_id: accel-bias, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.0,
     onset_s: 6.0, duration_s: 0.0}
