# The lead's default run: a short hover with three faults (bin/hil demo).
# Schema: src/hil_faults/README.md ("Campaign files"). Times in s since the campaign start.
name: default
description: >-
  20 s hover of the quadrotor with the Pixhawk 4 sensor set; an accelerometer bias on x,
  a gyro noise burst and a frozen barometer, one after the other.
seed: 1
duration_s: 20.0
physics_rate_hz: 1000.0
start_epoch: "2025-06-01T12:00:00Z"
vehicle: quad_x_f450          # config/vehicles/quad_x_f450.yaml (the paper's DJI F450)
home: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
wind: {vel_ned_mps: [0.0, 0.0, 0.0], gust_std_mps: 0.0, gust_tau_s: 2.0}
ambient: {temp_offset_degc: 0.0}
task: {type: hover, alt_m: 5.0}                 # hil_dynamics flight task schema
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
  baro0: {chip: ms5611, rate_hz: 50.0}
  gnss0: {chip: ublox_m8n, rate_hz: 5.0, fidelity: simple}
faults:
  - {fault_id: accel-bias-x, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.5,
     onset_s: 6.0, duration_s: 4.0}
  - {fault_id: gyro-noise, target: imu0, quantity: gyro, mode: noise, magnitude: 10.0,
     params: {std: 0.02}, onset_s: 10.0, duration_s: 3.0}
  - {fault_id: baro-stuck, target: baro0, quantity: pressure, mode: stuck, onset_s: 14.0,
     duration_s: 4.0}
