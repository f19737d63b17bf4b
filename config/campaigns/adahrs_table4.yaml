# ADAHRS paper Table 4: the simulated sensor faults (GNSS receiver faults of Table 3 and the AHRS
# null output and temperature faults), some overlapping, on a level circuit.
name: adahrs_table4
description: >-
  GNSS PLL down 16-46 s, satellites reduced 60-90 s, receiver filter down 100-130 s,
  accelerometer null output from 150 s, accelerometer temperature increase from 50 s.
seed: 4
duration_s: 200.0
physics_rate_hz: 1000.0
start_epoch: "2018-02-11T12:00:00Z"   # within the Feb 2018 almanac's valid days (config/gnss/README.md); the field model is WMM-2015v2
vehicle: quad_x_f450
home: {lat_deg: 40.851, lon_deg: 14.268, alt_m: 100.0}
wind: {vel_ned_mps: [0.0, 0.0, 0.0]}
ambient: {temp_offset_degc: 0.0}
task: {type: circle, alt_m: 30.0, radius_m: 60.0, speed_mps: 8.0}
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
  baro0: {chip: ms5611, rate_hz: 50.0}
  gnss0: {chip: ublox_m8n, rate_hz: 1.0, fidelity: constellation}
faults:
  - {fault_id: t4-pll-down, target: gnss0, layer: receiver, mode: pll_loss, onset_s: 16.0,
     duration_s: 30.0}
  # "reduced number of visible satellites": half of those in view, chosen by the seed
  - {fault_id: t4-sats-reduced, target: gnss0, layer: receiver, mode: sat_loss,
     params: {fraction: 0.5}, onset_s: 60.0, duration_s: 30.0}
  - {fault_id: t4-kf-down, target: gnss0, layer: receiver, mode: filter_freeze, onset_s: 100.0,
     duration_s: 30.0}
  # the paper's null output altered n_x and n_y; it lasts to the end of the run
  - {fault_id: t4-accel-null, target: imu0, quantity: accel, axes: xy, mode: null, onset_s: 150.0,
     duration_s: 0.0}
  # temperature increase "with given slope" (the paper's dedicated run used 2 K/s): 0.2 degC/s,
  # capped at +30 degC, on the whole IMU die (quantity empty)
  - {fault_id: t4-accel-temp, target: imu0, mode: temperature, magnitude: 0.2,
     params: {max_delta_degc: 30.0}, onset_s: 50.0, duration_s: 0.0}
