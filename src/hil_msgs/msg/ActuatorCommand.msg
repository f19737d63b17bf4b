# Normalised actuator outputs, from the built-in controller or an external autopilot.
# Motors 0..1 (throttle), control surfaces and steering -1..1. The channel order is the airframe's
# (the airframe file in config/vehicles, key actuators).
uint8 SOURCE_INTERNAL=0             # built-in controller on true state
uint8 SOURCE_MAVLINK=1              # HIL_ACTUATOR_CONTROLS from PX4
uint8 SOURCE_FPGA=2                 # PWM capture from the FPGA link
uint8 SOURCE_EXTERNAL=3             # any other publisher
std_msgs/Header header
uint64 t_ns                         # sim time the command applies from [ns]
float32[] controls                  # normalised outputs [-1..1 or 0..1]
uint8 source
bool armed
bool lockstep                       # sender waits for the next sensor step
