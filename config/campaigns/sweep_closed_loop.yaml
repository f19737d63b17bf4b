# Base of the closed-loop sweeps (config/sweeps/rflymad_style.yaml, boundary_*.yaml): the quadrotor
# flown by the reference autopilot (with its fault-free twin for the run summary) with ONE fault,
# faults[0] (id f1), that the sweeps retarget (target, quantity, layer, mode, magnitude, onset).
# As shipped: a 0.5 m/s^2 accel x bias on imu0 from 5 s to the end of a 30 s hover, recorded with
# the dataset profile (100 Hz truth, zstd: about 8 MB per minute instead of 102 MB).
base: default.yaml
name: sweep_closed_loop
description: >-
  Closed-loop base of the sweeps: the reference autopilot flies the task, one fault f1 from 5 s to
  the end; the sweeps set its kind, magnitude and onset and the flight task.
duration_s: 30.0
dut: {name: reference, twin: true}
record: {profile: dataset, truth_rate_hz: 100.0, compression: zstd}
task: {type: hover, alt_m: 5.0}
faults:
  - {fault_id: f1, target: imu0, quantity: accel, axes: x, layer: measurement, mode: bias,
     magnitude: 0.5, onset_s: 5.0, duration_s: 0.0}
