# DJI F450-class quadrotor X, 1.5 kg: the default vehicle.
# Parameter source: flyeval.com (the FPGA paper's footnote 1) model "Quadcopter-450mm-1.5kg-7min-DJI"
# (mass, inertia, C_T, C_M, C_R, omega_b, T_m, C_d, C_dm, as quoted in public MATLAB scripts that load that
# model); arm length from the DJI F450 frame (450 mm motor-to-motor diagonal); landing-gear geometry estimated.
name: quad_x_f450
kind: multirotor
description: DJI F450-class quadrotor X (PX4 motor order), 1.5 kg, 10 in propellers
sources:
  mass_kg: flyeval Quadcopter-450mm-1.5kg-7min-DJI
  inertia_kgm2: flyeval Quadcopter-450mm-1.5kg-7min-DJI (diag 1.745e-2, 1.745e-2, 3.175e-2)
  arm_m: DJI F450 frame, 450 mm diagonal -> 0.225 m
  motors: flyeval (C_T 1.105e-5 N/(rad/s)^2, C_M 1.489e-7 N m/(rad/s)^2, C_R 646.53 rad/s, omega_b 324.68 rad/s, T_m 0.0136 s)
  drag: flyeval (C_d 6.579e-2 N/(m/s)^2, C_dm 9.012e-3 N m/(rad/s)^2, both taken as quadratic)
  contacts: estimated landing gear, feet 0.12 m below the CG
mass_kg: 1.5
inertia_kgm2: [1.745e-2, 1.745e-2, 3.175e-2]
drag:
  force_n_per_mps2: [6.579e-2, 6.579e-2, 6.579e-2]
  moment_nm_per_radps2: [9.012e-3, 9.012e-3, 9.012e-3]
# ActuatorCommand channel order = PX4 quad X: 1 front-right ccw, 2 rear-left ccw, 3 front-left cw, 4 rear-right cw
# positions: 0.225 m arm at 45 deg -> 0.1591 m in x and y; rotor plane 3 cm above the CG
actuators:
  - {name: m1_front_right, type: motor, pos_frd_m: [0.1591, 0.1591, -0.03], spin: ccw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
  - {name: m2_rear_left, type: motor, pos_frd_m: [-0.1591, -0.1591, -0.03], spin: ccw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
  - {name: m3_front_left, type: motor, pos_frd_m: [0.1591, -0.1591, -0.03], spin: cw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
  - {name: m4_rear_right, type: motor, pos_frd_m: [-0.1591, 0.1591, -0.03], spin: cw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
contacts:  # landing-gear feet (spring-damper, Coulomb friction); stiffness default: 5 mm static deflection
  - {pos_frd_m: [0.10, 0.10, 0.12], friction: 0.6}
  - {pos_frd_m: [0.10, -0.10, 0.12], friction: 0.6}
  - {pos_frd_m: [-0.10, 0.10, 0.12], friction: 0.6}
  - {pos_frd_m: [-0.10, -0.10, 0.12], friction: 0.6}
controller: {}  # defaults (see README: multirotor gains)
