# One decision of the device under test (estimator, instance selector, failsafes, mission), with its
# time and reason: armed, aligned, ekf_flag, imu_failover, failsafe_estimator, failsafe_gnss_loss,
# failsafe_motor_cut, mission_item, landed, mode, ...
std_msgs/Header header
uint64 t_ns                         # sim time of the decision [ns]
string kind
string reason
int16 instance                      # the sensor / estimator instance concerned (-1: none)
float64 value                       # the figure that triggered it (test ratio, tilt deg, ...)
