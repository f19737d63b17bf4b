# Ground vehicle: 1/10-scale four-wheel rover (Ackermann steering on the front axle, rear-wheel drive).
# Parameter source: estimates for a 4.5 kg 1/10 RC car (0.45 x 0.28 x 0.15 m box inertia, 0.33 m wheelbase,
# 0.28 m track, CG 8 cm above the contact patches); drive motor per the FPGA paper's eq. 1 (wheel surface
# speed 0.05 m/s per rad/s -> 10 m/s at full throttle); linear tyre with a friction circle (mu 0.8).
name: rover
kind: rover
description: 1/10-scale rover, 4.5 kg, front steering, rear drive
sources:
  all: estimates for a 1/10 RC car (see header)
mass_kg: 4.5
inertia_kgm2: [0.0378, 0.0844, 0.105]
drag:
  force_n_per_mps2: [0.05, 0.1, 0.1]
  moment_nm_per_radps: [0.0, 0.0, 0.0]
# channel order: throttle (drive motor, 0..1), steering (-1..1, positive = right)
actuators:
  - {name: throttle, type: motor, role: drive, c_r_radps: 200.0, omega_b_radps: 0.0, t_m_s: 0.15,
     wheel_speed_mps_per_radps: 0.05}
  - {name: steering, type: servo, role: steering, max_deflection_deg: 30, tau_s: 0.05}
ground:
  cornering_stiffness_n_per_rad: 60.0
  longitudinal_stiffness_n_per_mps: 100.0
  rolling_resistance: 0.02
  wheelbase_m: 0.33
contacts:  # wheels: suspension spring-damper (default 5 mm static deflection)
  - {pos_frd_m: [0.165, 0.14, 0.08], wheel: true, steer: true, friction: 0.8}
  - {pos_frd_m: [0.165, -0.14, 0.08], wheel: true, steer: true, friction: 0.8}
  - {pos_frd_m: [-0.165, 0.14, 0.08], wheel: true, drive: true, friction: 0.8}
  - {pos_frd_m: [-0.165, -0.14, 0.08], wheel: true, drive: true, friction: 0.8}
controller:
  cruise_speed_mps: 2.0
