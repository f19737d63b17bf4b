# A RflyMAD-style fault dataset (Le et al. 2024, RflyMAD: 11 fault types over 6 flight statuses),
# flown closed loop by the reference autopilot with its fault-free twin (the run summary's outcome,
# detection delay, time to failsafe / loss of control, errors vs the twin; aggregate.csv per sweep).
#
# 13 fault types (the sensor modes of the catalogue on imu0/mag0/baro0/gnss0, plus motor and
# all-rotor loss of effectiveness) x their magnitudes (31 fault cases) x 6 flight statuses (hover,
# climb, descend, cruise, turn, waypoint mission) x 5 seeds (replicates) = 930 runs of 60 s, the
# fault from 20 s to the end. replicates: 30 gives 5,580 runs, the size of RflyMAD (5,629 cases).
#   bin/hil sweep config/sweeps/rflymad_style.yaml --dry-run        # the 930 runs, each checked
#   bin/hil sweep config/sweeps/rflymad_style.yaml                  # -> runs/sweeps/rflymad_style
#   bin/hil report runs/sweeps/rflymad_style                        # aggregate + sensitivity tables
name: rflymad_style
description: 13 sensor and actuator fault types x magnitudes x 6 flight statuses x 5 seeds, closed loop, 60 s
base: ../campaigns/sweep_closed_loop.yaml
seed: 20260517
strategy: grid
replicates: 5
seed_policy: common   # seed r for replicate r at every point: the fault is the only difference between cells
parameters:
  duration_s: [60.0]
  faults.0.onset_s: [20.0]
  # the six flight statuses (task files of hil_dynamics' schema; the aggregate names circle "turn"
  # and waypoints "mission")
  task:
    - {type: hover, alt_m: 5.0}
    - {type: climb, alt_m: 5.0, target_alt_m: 35.0, rate_mps: 0.5}
    - {type: descend, alt_m: 35.0, target_alt_m: 5.0, rate_mps: 0.5}
    - {type: cruise, alt_m: 10.0, heading_deg: 0.0, speed_mps: 5.0}
    - {type: circle, alt_m: 10.0, radius_m: 15.0, speed_mps: 3.0}
    - {type: waypoints, alt_m: 10.0, speed_mps: 3.0,
       waypoints: [[20.0, 0.0], [20.0, 20.0], [0.0, 20.0], [0.0, 0.0], [20.0, 0.0], [20.0, 20.0]]}
  # fault type x magnitude: [target, quantity, axes, layer, mode, magnitude]
  faults.0.target,faults.0.quantity,faults.0.axes,faults.0.layer,faults.0.mode,faults.0.magnitude:
    - [imu0, accel, x, measurement, bias, 0.5]          # accelerometer bias [m/s^2]
    - [imu0, accel, x, measurement, bias, 2.0]
    - [imu0, accel, x, measurement, bias, 5.0]
    - [imu0, gyro, x, measurement, bias, 0.02]          # gyroscope bias [rad/s]
    - [imu0, gyro, x, measurement, bias, 0.1]
    - [imu0, gyro, x, measurement, bias, 0.5]
    - [imu0, accel, xyz, measurement, noise, 5.0]       # accelerometer noise: gain on the chip's noise
    - [imu0, accel, xyz, measurement, noise, 20.0]
    - [imu0, accel, xyz, measurement, noise, 50.0]
    - [imu0, gyro, xyz, measurement, noise, 5.0]        # gyroscope noise gain
    - [imu0, gyro, xyz, measurement, noise, 20.0]
    - [imu0, gyro, xyz, measurement, noise, 50.0]
    - [imu0, accel, xyz, measurement, stuck, 0.0]       # IMU output frozen
    - [mag0, mag, x, measurement, bias, 1.0e-5]         # magnetometer bias [T] (the field is ~4.8e-5 T)
    - [mag0, mag, x, measurement, bias, 5.0e-5]
    - [mag0, mag, x, measurement, bias, 2.0e-4]
    - [mag0, mag, xyz, measurement, stuck, 0.0]         # magnetometer frozen
    - [baro0, pressure, xyz, measurement, drift, 5.0]   # barometer drift [Pa/s] (12 Pa ~ 1 m)
    - [baro0, pressure, xyz, measurement, drift, 20.0]
    - [baro0, pressure, xyz, measurement, drift, 50.0]
    - [baro0, pressure, xyz, measurement, stuck, 0.0]   # barometer frozen
    - [gnss0, position, x, measurement, drift, 0.2]     # GNSS position drift north [m/s]
    - [gnss0, position, x, measurement, drift, 1.0]
    - [gnss0, position, x, measurement, drift, 3.0]
    - [gnss0, position, xyz, measurement, "off", 0.0]   # GNSS outage (no fixes delivered)
    - [motor0, "", xyz, actuator, loe, 0.8]             # motor 0 loss of effectiveness (factor left)
    - [motor0, "", xyz, actuator, loe, 0.5]
    - [motor0, "", xyz, actuator, loe, 0.2]
    - [motors, "", xyz, actuator, loe, 0.9]             # every rotor (propeller wear, low battery voltage)
    - [motors, "", xyz, actuator, loe, 0.75]
    - [motors, "", xyz, actuator, loe, 0.6]
