# One fault per sensor and measurement mode over the default hover, three noise seeds each:
# the labelled data set of FPGA paper section 6.3 in one command (28 faults x 3 = 84 runs).
# `faults.0` is replaced by a whole fault mapping per point.
name: sensor_mode_matrix
description: every measurement mode of FPGA Fig. 9 on imu0 accel, mag0, baro0 and gnss0 position
base: ../campaigns/modes/imu0_bias.yaml
seed: 6300
strategy: grid
replicates: 3
seed_policy: common        # replicate r has the same noise seed at every point: paired comparisons
parameters:
  faults.0:
    - {fault_id: imu0-bias, target: imu0, quantity: accel, mode: bias, magnitude: 0.5, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: imu0-drift, target: imu0, quantity: accel, mode: drift, magnitude: 0.1, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: imu0-noise, target: imu0, quantity: accel, mode: noise, magnitude: 10.0, params: {std: 0.3}, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: imu0-spike, target: imu0, quantity: accel, mode: spike, magnitude: 100.0, params: {samples: 2, train_period_s: 1.0}, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: imu0-stuck, target: imu0, quantity: accel, mode: stuck, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: imu0-null, target: imu0, quantity: accel, mode: null, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: imu0-scale, target: imu0, quantity: accel, mode: scale, magnitude: 1.5, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: mag0-bias, target: mag0, quantity: mag, mode: bias, magnitude: 1.0e-05, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: mag0-drift, target: mag0, quantity: mag, mode: drift, magnitude: 1.0e-06, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: mag0-noise, target: mag0, quantity: mag, mode: noise, magnitude: 10.0, params: {std: 1.0e-06}, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: mag0-spike, target: mag0, quantity: mag, mode: spike, magnitude: 0.0005, params: {samples: 1, train_period_s: 1.0}, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: mag0-stuck, target: mag0, quantity: mag, mode: stuck, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: mag0-null, target: mag0, quantity: mag, mode: null, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: mag0-scale, target: mag0, quantity: mag, mode: scale, magnitude: 1.3, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: baro0-bias, target: baro0, quantity: pressure, mode: bias, magnitude: 50.0, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: baro0-drift, target: baro0, quantity: pressure, mode: drift, magnitude: 5.0, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: baro0-noise, target: baro0, quantity: pressure, mode: noise, magnitude: 10.0, params: {std: 5.0}, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: baro0-spike, target: baro0, quantity: pressure, mode: spike, magnitude: 2000.0, params: {samples: 1, train_period_s: 1.0}, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: baro0-stuck, target: baro0, quantity: pressure, mode: stuck, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: baro0-null, target: baro0, quantity: pressure, mode: null, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: baro0-scale, target: baro0, quantity: pressure, mode: scale, magnitude: 1.002, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: gnss0-bias, target: gnss0, quantity: position, mode: bias, magnitude: 5.0, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: gnss0-drift, target: gnss0, quantity: position, mode: drift, magnitude: 0.5, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: gnss0-noise, target: gnss0, quantity: position, mode: noise, magnitude: 5.0, params: {std: 3.0}, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: gnss0-spike, target: gnss0, quantity: position, mode: spike, magnitude: 50.0, params: {samples: 1, train_period_s: 2.0}, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: gnss0-stuck, target: gnss0, quantity: position, mode: stuck, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: gnss0-null, target: gnss0, quantity: position, mode: null, onset_s: 8.0, duration_s: 6.0}
    - {fault_id: gnss0-scale, target: gnss0, quantity: position, mode: scale, magnitude: 1.2, onset_s: 8.0, duration_s: 6.0}
