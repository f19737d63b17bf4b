# Fixed wing: the Aerosonde UAV of Beard & McLain, "Small Unmanned Aircraft: Theory and Practice" (2012),
# appendix E (mass, inertia, geometry and every aerodynamic coefficient below, their stall blend M and alpha0).
# Propulsion replaced by the FPGA paper's eq. 1 motor with a thrust that falls with airspeed,
# T = k_T w^2 - k_TV w V_a, sized (estimate) for 80 N static thrust and zero thrust at 50 m/s full throttle.
name: fixed_wing
kind: fixed_wing
description: Aerosonde-class fixed wing, 13.5 kg, 2.9 m span, ailerons/elevator/rudder + tractor propeller
sources:
  mass_kg: Beard & McLain app. E (Aerosonde)
  inertia_kgm2: Beard & McLain app. E (Jx 0.8244, Jy 1.135, Jz 1.759, Jxz 0.1204)
  aero: Beard & McLain app. E
  propulsion: estimate (eq. 1 motor, see header)
mass_kg: 13.5
inertia_kgm2: [0.8244, 1.135, 1.759, 0.1204]   # [Jx, Jy, Jz, Jxz]
aero:
  wing_area_m2: 0.55
  span_m: 2.8956
  chord_m: 0.18994
  oswald: 0.9
  alpha_stall_rad: 0.4712
  stall_blend: 50
  CL0: 0.28
  CL_alpha: 3.45
  CL_q: 0.0
  CL_de: -0.36
  CD_p: 0.0437
  CD_q: 0.0
  CD_de: 0.0
  Cm0: -0.02338
  Cm_alpha: -0.38
  Cm_q: -3.6
  Cm_de: -0.5
  CY0: 0.0
  CY_beta: -0.98
  CY_p: 0.0
  CY_r: 0.0
  CY_da: 0.0
  CY_dr: -0.17
  Cl0: 0.0
  Cl_beta: -0.12
  Cl_p: -0.26
  Cl_r: 0.14
  Cl_da: 0.08
  Cl_dr: 0.105
  Cn0: 0.0
  Cn_beta: 0.25
  Cn_p: 0.022
  Cn_r: -0.35
  Cn_da: 0.06
  Cn_dr: -0.032
# channel order as PX4's fixed-wing control group: roll (aileron), pitch (elevator), yaw (rudder), throttle
actuators:
  - {name: aileron, type: servo, role: aileron, max_deflection_deg: 25, tau_s: 0.03}
  - {name: elevator, type: servo, role: elevator, max_deflection_deg: 25, tau_s: 0.03}
  - {name: rudder, type: servo, role: rudder, max_deflection_deg: 25, tau_s: 0.03}
  - {name: throttle, type: motor, role: propeller, pos_frd_m: [0.5, 0.0, 0.0], axis_frd: [1.0, 0.0, 0.0], spin: ccw,
     k_thrust_n_per_radps2: 8.0e-5, k_torque_nm_per_radps2: 1.0e-6, k_thrust_airspeed_n_per_radps_mps: 1.6e-3,
     c_r_radps: 1000.0, omega_b_radps: 0.0, t_m_s: 0.1}
contacts:  # tricycle gear (rests on the ground; ground roll/take-off is not modelled)
  - {pos_frd_m: [0.4, 0.0, 0.25]}
  - {pos_frd_m: [-0.15, 0.4, 0.25]}
  - {pos_frd_m: [-0.15, -0.4, 0.25]}
controller:
  cruise_speed_mps: 25.0
