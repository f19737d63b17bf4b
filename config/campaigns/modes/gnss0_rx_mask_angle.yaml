# Generated: one fault mode on one sensor over the default hover (base: default.yaml).
base: ../default.yaml
name: gnss0_rx_mask_angle
start_epoch: "2018-02-11T12:00:00Z"   # the constellation fidelity needs a date the shipped almanac (Feb 2018) covers
description: elevation mask set to magnitude [deg], optionally only in an azimuth sector (ADAHRS Table 3 mask angle change)
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
  baro0: {chip: ms5611, rate_hz: 50.0}
  gnss0: {chip: ublox_m8n, rate_hz: 5.0, fidelity: constellation}
faults:
  - {fault_id: gnss0-rx-mask_angle, target: gnss0, layer: receiver, mode: mask_angle, onset_s: 8.0, duration_s: 6.0, magnitude: 40.0}
