# FPGA paper Fig. 10: a quadrotor reliability test on an autonomous mission. An accelerometer noise
# fault first (the vehicle vibrates but keeps flying), then an open circuit of the accelerometer's
# communication circuit (the paper's vehicle crashed: no hardware redundancy).
name: fpga_fig10
description: >-
  Waypoint mission; accel noise 30-60 s, then SPI MISO open circuit on the IMU from 80 s on.
seed: 10
duration_s: 110.0
physics_rate_hz: 1000.0
start_epoch: "2025-06-01T12:00:00Z"
vehicle: quad_x_f450
home: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
wind: {vel_ned_mps: [1.0, 0.5, 0.0], gust_std_mps: 0.3, gust_tau_s: 2.0}
ambient: {temp_offset_degc: 0.0}
task: {type: waypoints, alt_m: 10.0, speed_mps: 3.0,
       waypoints: [[20.0, 0.0], [20.0, 20.0], [0.0, 20.0], [0.0, 0.0], [10.0, 10.0, 15.0]]}
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
  baro0: {chip: ms5611, rate_hz: 50.0}
  gnss0: {chip: ublox_m8n, rate_hz: 5.0, fidelity: simple}
faults:
  - {fault_id: fig10-accel-noise, target: imu0, quantity: accel, mode: noise, magnitude: 30.0,
     params: {std: 2.0}, onset_s: 30.0, duration_s: 30.0}
  - {fault_id: fig10-bus-open, target: imu0, layer: communication, mode: open,
     params: {line: miso}, onset_s: 80.0, duration_s: 0.0}
