# Hexarotor X, 2.4 kg (DJI F550-class frame, 550 mm diagonal), same motor/propeller class as quad_x_f450.
# Parameter source: motors and drag per rotor as quad_x_f450 (flyeval F450 set); inertia estimated from point
# masses (six 60 g motor + propeller units at 0.275 m) plus a 1.5 kg central body (0.2 x 0.2 x 0.1 m box);
# drag scaled with frontal area (x1.3).
name: hexa_x
kind: multirotor
description: Hexarotor X (PX4 motor order), 2.4 kg, F550-class
sources:
  mass_kg: F550-class take-off weight (estimate)
  inertia_kgm2: estimated (point masses + box), see header
  motors: as quad_x_f450 (flyeval)
mass_kg: 2.4
inertia_kgm2: [0.035, 0.035, 0.060]
drag:
  force_n_per_mps2: [8.5e-2, 8.5e-2, 8.5e-2]
  moment_nm_per_radps2: [1.2e-2, 1.2e-2, 1.2e-2]
# PX4 hexa X order: 1 right cw, 2 left ccw, 3 front-left cw, 4 rear-right ccw, 5 front-right ccw, 6 rear-left cw
# arm 0.275 m at bearings 90, 270, 330, 150, 30, 210 deg from the nose
actuators:
  - {name: m1_right, type: motor, pos_frd_m: [0.0, 0.275, -0.03], spin: cw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
  - {name: m2_left, type: motor, pos_frd_m: [0.0, -0.275, -0.03], spin: ccw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
  - {name: m3_front_left, type: motor, pos_frd_m: [0.23816, -0.1375, -0.03], spin: cw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
  - {name: m4_rear_right, type: motor, pos_frd_m: [-0.23816, 0.1375, -0.03], spin: ccw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
  - {name: m5_front_right, type: motor, pos_frd_m: [0.23816, 0.1375, -0.03], spin: ccw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
  - {name: m6_rear_left, type: motor, pos_frd_m: [-0.23816, -0.1375, -0.03], spin: cw,
     k_thrust_n_per_radps2: 1.105e-5, k_torque_nm_per_radps2: 1.489e-7, c_r_radps: 646.53, omega_b_radps: 324.68, t_m_s: 0.0136}
contacts:
  - {pos_frd_m: [0.12, 0.12, 0.15]}
  - {pos_frd_m: [0.12, -0.12, 0.15]}
  - {pos_frd_m: [-0.12, 0.12, 0.15]}
  - {pos_frd_m: [-0.12, -0.12, 0.15]}
controller: {}
