# FPGA paper Fig. 9: every fault of section 5 on the accelerometer x axis during hover, one after
# the other (8 s each, 4 s healthy in between), so each trace segment shows one fault.
name: fpga_fig9_accel_x
description: >-
  Fig. 9 (a)-(h): scale, bias, drift, noise, spike, open and short of the sensitive element, and
  open/short of the communication circuit, all on ICM-20689 accel x while hovering.
seed: 9
duration_s: 124.0
physics_rate_hz: 1000.0
start_epoch: "2025-06-01T12:00:00Z"
vehicle: quad_x_f450
home: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
wind: {vel_ned_mps: [0.0, 0.0, 0.0]}
ambient: {temp_offset_degc: 0.0}
task: {type: hover, alt_m: 5.0}
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
  baro0: {chip: ms5611, rate_hz: 50.0}
  gnss0: {chip: ublox_m8n, rate_hz: 5.0, fidelity: simple}
faults:
  # (a) scale fault, eq. 18: x1.8
  - {fault_id: fig9a-scale, target: imu0, quantity: accel, axes: x, mode: scale, magnitude: 1.8,
     onset_s: 10.0, duration_s: 8.0}
  # (b) bias fault, eq. 19: +1 m/s^2
  - {fault_id: fig9b-bias, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 1.0,
     onset_s: 22.0, duration_s: 8.0}
  # (c) drift fault, eq. 20: 0.25 m/s^2 per s from t_s
  - {fault_id: fig9c-drift, target: imu0, quantity: accel, axes: x, mode: drift, magnitude: 0.25,
     onset_s: 34.0, duration_s: 8.0}
  # (d) noise fault, eq. 21: 20 x the chip noise plus 0.3 m/s^2 white noise
  - {fault_id: fig9d-noise, target: imu0, quantity: accel, axes: x, mode: noise, magnitude: 20.0,
     params: {std: 0.3}, onset_s: 46.0, duration_s: 8.0}
  # (e) spike fault, eq. 22: 60 m/s^2 for 2 samples, every 1.5 s
  - {fault_id: fig9e-spike, target: imu0, quantity: accel, axes: x, mode: spike, magnitude: 60.0,
     params: {samples: 2, train_period_s: 1.5}, onset_s: 58.0, duration_s: 8.0}
  # (f) open fault of the sensitive element: output 0
  - {fault_id: fig9f-open, target: imu0, quantity: accel, axes: x, mode: open, onset_s: 70.0,
     duration_s: 8.0}
  # (g) short fault of the sensitive element: output at the + rail (full scale)
  - {fault_id: fig9g-short, target: imu0, quantity: accel, axes: x, mode: short, onset_s: 82.0,
     duration_s: 8.0}
  # (h) open then short circuit of the communication circuit (eq. 24, 25) on the ACCEL_XOUT_H/L
  # bytes of the SPI burst read (byte 0 is the command byte, bytes 1-2 are accel x)
  - {fault_id: fig9h-bus-open, target: imu0, layer: communication, mode: open,
     params: {line: miso, byte_offset: 1, byte_count: 2}, onset_s: 94.0, duration_s: 8.0}
  - {fault_id: fig9h-bus-short, target: imu0, layer: communication, mode: short,
     params: {line: miso, byte_offset: 1, byte_count: 2}, onset_s: 106.0, duration_s: 8.0}
