# Reference autopilot parameters for the hexarotor X (the DUT's own airframe file, as a PX4
# airframe file + parameter set would say; values copied from config/vehicles/hexa_x.yaml by hand,
# the platform's file is never read by the DUT). Units in the key names; gains in SI (see the README).
vehicle: hexa_x
description: hexarotor X, F550-class, PX4 motor order (1 R cw, 2 L ccw, 3 FL cw, 4 RR ccw, 5 FR ccw, 6 RL cw)
home: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}  # PX4 SITL default home; ellipsoidal height
airframe:
  mass_kg: 2.4
  inertia_kgm2: [0.035, 0.035, 0.060]
  hover_throttle: 0.42  # (sqrt(m g / 6 / k_T) - omega_b) / c_r
  rotors:
    - {name: m1_right, pos_frd_m: [0.0, 0.275, -0.03], spin: cw, k_thrust_n_per_radps2: 1.105e-5,
       k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68}
    - {name: m2_left, pos_frd_m: [0.0, -0.275, -0.03], spin: ccw, k_thrust_n_per_radps2: 1.105e-5,
       k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68}
    - {name: m3_front_left, pos_frd_m: [0.23816, -0.1375, -0.03], spin: cw, k_thrust_n_per_radps2: 1.105e-5,
       k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68}
    - {name: m4_rear_right, pos_frd_m: [-0.23816, 0.1375, -0.03], spin: ccw, k_thrust_n_per_radps2: 1.105e-5,
       k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68}
    - {name: m5_front_right, pos_frd_m: [0.23816, 0.1375, -0.03], spin: ccw, k_thrust_n_per_radps2: 1.105e-5,
       k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68}
    - {name: m6_rear_left, pos_frd_m: [-0.23816, -0.1375, -0.03], spin: cw, k_thrust_n_per_radps2: 1.105e-5,
       k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68}
control:
  rate_hz: 250
  pos_p: [0.95, 0.95, 1.0]      # MPC_XY_P, MPC_Z_P [1/s]
  vel_p: [1.8, 1.8, 4.0]        # MPC_XY_VEL_P_ACC, MPC_Z_VEL_P_ACC [1/s]
  vel_i: [0.4, 0.4, 2.0]        # MPC_XY_VEL_I_ACC, MPC_Z_VEL_I_ACC [1/s^2]
  vel_d: [0.2, 0.2, 0.0]        # MPC_XY_VEL_D_ACC, MPC_Z_VEL_D_ACC [1]
  att_p: [6.5, 6.5, 2.8]        # MC_ROLL_P, MC_PITCH_P, MC_YAW_P [1/s]
  yaw_weight: 0.4               # MC_YAW_WEIGHT
  rate_p: [20.0, 20.0, 8.0]     # [rad/s^2 per rad/s] (angular-acceleration units, torque = J alpha)
  rate_i: [10.0, 10.0, 4.0]     # [rad/s^2 per rad]
  rate_d: [0.3, 0.3, 0.0]       # [rad/s^2 per rad/s^2]
  rate_i_limit_radps2: 10.0
  tilt_max_deg: 35.0            # MPC_TILTMAX_AIR
  vel_xy_max_mps: 8.0
  vel_up_max_mps: 3.0           # MPC_Z_VEL_MAX_UP
  vel_down_max_mps: 1.5         # MPC_Z_VEL_MAX_DN
  acc_xy_max_mps2: 5.0
  rate_max_rp_degps: 220.0      # MC_ROLLRATE_MAX
  rate_max_yaw_degps: 200.0     # MC_YAWRATE_MAX
  thrust_min: 0.08              # fraction of the full thrust (MPC_THR_MIN 0.12 of throttle)
  thrust_max: 0.95
  airmode: false                # MC_AIRMODE
  land_speed_mps: 0.7           # MPC_LAND_SPEED
  d_filter_tau_s: 0.01
  land_detect_time_s: 1.0
  auto_arm: true
ekf:
  gyro_noise_radps: 0.015       # EKF2_GYR_NOISE
  accel_noise_mps2: 0.35        # EKF2_ACC_NOISE
  gyro_bias_noise_radps2: 0.001 # EKF2_GYR_B_NOISE
  accel_bias_noise_mps3: 0.003  # EKF2_ACC_B_NOISE
  bad_accel_noise_mps2: 4.9     # EKF2 BADACC_BIAS_PNOISE: accel noise while bad_accel_vertical
  gnss_pos_noise_m: 0.5         # EKF2_GPS_P_NOISE
  gnss_vel_noise_mps: 0.3       # EKF2_GPS_V_NOISE
  baro_noise_m: 3.5             # EKF2_BARO_NOISE
  heading_noise_rad: 0.3        # EKF2_HEAD_NOISE
  gnss_pos_gate: 5.0            # EKF2_GPS_P_GATE [SD]
  gnss_vel_gate: 5.0            # EKF2_GPS_V_GATE
  baro_gate: 5.0                # EKF2_BARO_GATE
  heading_gate: 2.6             # EKF2_HDG_GATE
  gnss_delay_s: 0.11            # EKF2_GPS_DELAY
  mag_declination_deg: 3.55     # home (Zurich), WMM2025 at 2026.0
  mag_strength_gauss: 0.484     # WMM2025 total intensity at home
  mag_strength_tolerance: 0.3
  gnss_timeout_s: 2.0
  baro_timeout_s: 1.0
  mag_timeout_s: 2.0
  imu_timeout_s: 0.1
  align_time_s: 1.0
  gnss_max_eph_m: 5.0           # EKF2_REQ_EPH 3 m, relaxed for the simple receiver's accuracy figure
  gnss_min_sats: 6              # EKF2_REQ_NSATS
  gnss_reset_timeout_s: 5.0     # EKF2_NOAID_TOUT
  baro_offset_tau_s: 100.0
  imu_stuck_time_s: 0.1
  imu_consistency_gyro_radps: 0.09   # ArduPilot INS gyro consistency 5 deg/s
  imu_consistency_accel_mps2: 0.75   # ArduPilot INS accel consistency
  imu_consistency_time_s: 0.5
failsafe:
  estimator_action: land        # none | land | descend
  estimator_test_ratio: 1.0
  estimator_time_s: 1.0
  gnss_loss_action: altitude_hold  # none | altitude_hold | land
  gnss_rejection_time_s: 3.0
  tilt_max_deg: 60.0
  tilt_time_s: 0.5
  impact_accel_mps2: 40.0
  impact_speed_mps: 2.0
  descend_rate_mps: 1.0
  descend_thrust: 0.9
