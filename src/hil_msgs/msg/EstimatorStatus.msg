# The device under test's estimator health, with the meaning of PX4's estimator_status: one message
# per estimator instance (one per IMU) per status period. Innovations are observation minus
# prediction; a test ratio is innovation^2 / (gate^2 * innovation variance): > 1 means rejected.
std_msgs/Header header
uint64 t_ns                         # sim time of the status [ns]
uint8 instance                      # the estimator instance (the IMU it runs on)
uint8 selected                      # the instance that drives control
float32[3] innov_vel_ned_mps        # GNSS velocity innovation, NED [m/s]
float32[2] innov_pos_ne_m           # GNSS horizontal position innovation [m]
float32 innov_hgt_m                 # height innovation (baro) [m]
float32 innov_heading_rad           # magnetometer heading innovation [rad]
float32 test_ratio_vel
float32 test_ratio_pos
float32 test_ratio_hgt
float32 test_ratio_heading
float32 combined_test_ratio         # the selector's health figure of this instance
uint32 fault_flags                  # estimator fault/rejection bits (names in fault_names)
uint32 control_mode_flags           # which aiding sources are in use (bits: see the autopilot README)
uint32 solution_status_flags        # attitude / velocity / position solution valid bits
float32 imu_consistency_gyro_radps  # this IMU's gyro difference to the others [rad/s]
float32 imu_consistency_accel_mps2  # this IMU's accel difference to the others [m/s^2]
string[] fault_names                # fault_flags as names
string mode                         # flight mode (mission, land, descend, altitude_hold, motor_cut, ...)
bool armed
