# Surface vessel: 1.2 m catamaran-style survey USV, 15 kg, one stern thruster and a rudder.
# Parameter source: estimates (1.2 x 0.5 x 0.2 m box inertia; four buoyancy points at the hull corners sized
# for a 6 cm draft; linear + quadratic hydrodynamic damping in the style of Fossen's manoeuvring models, no
# added mass); thruster per the FPGA paper's eq. 1 with an inflow-dependent thrust.
name: boat
kind: boat
description: small survey USV, 15 kg, stern thruster + rudder
sources:
  all: estimates (see header)
mass_kg: 15.0
inertia_kgm2: [0.3625, 1.85, 2.11]
drag:  # air drag of the superstructure
  force_n_per_mps2: [0.2, 0.4, 0.0]
hydro:
  water_density_kgpm3: 1025.0
  damping_linear: [2.0, 20.0, 0.0, 1.0, 2.0, 3.0]      # surge, sway, heave [N/(m/s)], roll, pitch, yaw [N m/(rad/s)]
  damping_quadratic: [4.0, 40.0, 0.0, 0.5, 1.0, 3.0]
  rudder_side_force_n_per_mps2_rad: 6.0
  rudder_wash_per_rad: 0.3
  rudder_x_m: -0.6
# channel order: throttle (0..1), rudder (-1..1, positive = turn to starboard)
actuators:
  - {name: throttle, type: motor, role: propeller, pos_frd_m: [-0.55, 0.0, 0.1], axis_frd: [1.0, 0.0, 0.0],
     k_thrust_n_per_radps2: 4.0e-4, k_thrust_airspeed_n_per_radps_mps: 0.032, c_r_radps: 400.0, omega_b_radps: 0.0,
     t_m_s: 0.1}
  - {name: rudder, type: servo, role: rudder, max_deflection_deg: 35, tau_s: 0.1}
contacts:  # buoyancy points at the hull bottom corners (0.1 m below the CG)
  - {pos_frd_m: [0.45, 0.2, 0.1], area_m2: 0.061, max_depth_m: 0.25, damping_nspm: 48.0}
  - {pos_frd_m: [0.45, -0.2, 0.1], area_m2: 0.061, max_depth_m: 0.25, damping_nspm: 48.0}
  - {pos_frd_m: [-0.45, 0.2, 0.1], area_m2: 0.061, max_depth_m: 0.25, damping_nspm: 48.0}
  - {pos_frd_m: [-0.45, -0.2, 0.1], area_m2: 0.061, max_depth_m: 0.25, damping_nspm: 48.0}
controller:
  cruise_speed_mps: 1.5
