# The default node graph for `hil launch`: each node its own process, as `ros2 run` would start it.
# The dynamics is the clock master in lockstep paced at real time (max_speed_factor 1.0); every
# other node runs on sim time (/clock), so fault onsets are sim-time exact. The recorder writes
# every /hil/* topic to runs/rec_<time> (MCAP) and closes the bag on Ctrl-C. Flow control: the dynamics
# waits for the recorder (ready, then at most recorder_lead_s past what it has written), so a loaded
# machine slows the simulation instead of losing samples; Ctrl-C stops the recorder last, once it
# has written everything the other nodes published.
# Inject faults while it runs: bin/hil fault inject imu0 bias --axis x --value 0.5 --at 10 --for 5
nodes:
  - package: hil_dynamics
    executable: dynamics_node
    name: dynamics
    stop_first: true  # on Ctrl-C: no new state first, so the sensors' last samples reach the bag
    parameters:
      vehicle: quad_x_f450
      mode: lockstep
      max_speed_factor: 1.0
      rate_hz: 1000.0
      task: "type: hover\nalt_m: 10\n"
      seed: 1
      recorder_progress: /recorder/progress  # flow control: never more than recorder_lead_s (0.05 s) past the bag
  - package: hil_sensors
    executable: imu_node
    name: imu0
    parameters: {instance: imu0, chip: icm20689, seed: 11, batch_size: 10, use_sim_time: true}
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
    parameters: {topics: ["/hil/*"], stamp_source: header, use_sim_time: true,
                 progress_topics: [/hil/truth, /hil/imu0/imu], ready_subscribers: 5}

# MAVLink preset for PX4 SITL (`bin/hil launch` runs `nodes` only; write the preset's graph with
#   python -m hil_adapter_bridge.mavlink.preset config/launch/default.yaml > runs/px4.yaml
# then `bin/hil launch runs/px4.yaml`, and start PX4: see the hil_adapter_bridge README, PX4 SITL).
# PX4's lockstep: physics and HIL_SENSOR at 250 Hz (SITL's IMU_INTEG_RATE; the 1 kHz chip content is
# averaged into each HIL_SENSOR), the vehicle on the ground, zero controls and disarmed until PX4
# arms, the dynamics stopping at each HIL_SENSOR time until PX4's answer to it (timeout 1 s, counted);
# it starts once the four sensors and the bridge listen to /hil/truth (wait_for_subscribers 5).
mavlink_px4:
  set:  # parameters merged into the nodes above, by node name
    dynamics: {rate_hz: 250.0, use_external_actuators: "true", lockstep_period_s: 0.004,
               lockstep_timeout_s: 1.0, max_speed_factor: 1.0, wait_for_subscribers: 5,
               task: "type: hover\nalt_m: 10\nstart: {on_ground: true}\n",
               recorder_progress: ""}  # PX4's lockstep is the pace (a second gate would fight its 1 s timeout)
    imu0: {batch_size: 1}
  add:  # nodes appended to the graph
    - package: hil_adapter_bridge
      executable: bridge_node
      name: bridge
      parameters: {mavlink_enabled: true, mavlink_host: 127.0.0.1, mavlink_port: 4560, mavlink_instance: 0,
                   mavlink_rate_hz: 250.0, use_sim_time: true}
