# The closed-loop node graph for `hil launch`: the default graph with the reference autopilot
# (hil_autopilot autopilot_node) flying the vehicle on the sensor topics, each node its own process.
# The dynamics is the clock master in lockstep with an external autopilot: every physics step
# (1 kHz) publishes /hil/truth + /clock and waits for the autopilot's ActuatorCommand, so the graph
# runs as fast as the slowest node allows (the real-time factor is in the hil_autopilot README) and
# every node runs on sim time. The IMU publishes every sample at once (batch_size 1: a batch would
# hold the samples the autopilot waits for, and lockstep would stall). Airborne hover start at
# 10 m; the autopilot's mission is the dynamics task as mission items (the hover: hold at 10 m).
# The recorder writes every /hil/* topic, the autopilot's /hil/dut/* included, to runs/rec_<time>.
# Inject faults while it runs: bin/hil fault inject imu0 noise --axis z --value 2.0 --at 10 --for 5
nodes:
  - package: hil_dynamics
    executable: dynamics_node
    name: dynamics
    parameters:
      vehicle: quad_x_f450
      mode: lockstep
      use_external_actuators: "true"
      lockstep_start: wait          # no step before the autopilot answers t = 0 (a deterministic start)
      lockstep_timeout_s: 1.0
      wait_for_subscribers: 4       # the sensor nodes (the recorder subscribes to what it has seen)
      rate_hz: 1000.0
      task: "type: hover\nalt_m: 10\n"
      seed: 1
  - package: hil_sensors
    executable: imu_node
    name: imu0
    parameters: {instance: imu0, chip: icm20689, seed: 11, batch_size: 1, use_sim_time: true}
  - package: hil_sensors
    executable: mag_node
    name: mag0
    parameters: {instance: mag0, chip: ist8310, seed: 12, use_sim_time: true}
  - package: hil_sensors
    executable: baro_node
    name: baro0
    parameters: {instance: baro0, chip: ms5611, seed: 13, use_sim_time: true}
  - package: hil_sensors
    executable: gnss_node
    name: gnss0
    parameters: {instance: gnss0, chip: ublox_m8n, seed: 14, use_sim_time: true}
  - package: hil_faults
    executable: fault_injector
    name: fault_injector
    parameters: {targets: [imu0, mag0, baro0, gnss0], use_sim_time: true}
  - package: hil_campaigns
    executable: recorder
    name: recorder
    parameters: {topics: ["/hil/*"], stamp_source: header, use_sim_time: true}
  - package: hil_autopilot
    executable: autopilot_node
    name: autopilot
    parameters:
      params: quad_x_f450
      imus: [imu0]
      mags: [mag0]
      baros: [baro0]
      gnss: [gnss0]
      imu_rate_hz: 1000.0           # the chips' sample rates (config/sensors): the lockstep rule's grid
      mag_rate_hz: 50.0
      baro_rate_hz: 100.0
      gnss_rate_hz: 5.0
      mission: "- {kind: hold, pos_ned_m: [0.0, 0.0, -10.0], duration_s: -1.0, yaw_rad: 0.0}\n"
      airborne_start: "{pos_ned_m: [0.0, 0.0, -10.0], vel_ned_mps: [0.0, 0.0, 0.0], quat_wxyz: [1.0, 0.0, 0.0, 0.0]}"
      status_rate_hz: 50.0
      use_sim_time: true
