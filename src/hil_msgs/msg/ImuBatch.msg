# Chip-rate IMU content for one publish period: gyro at the gyro ODR, accel at the accel ODR,
# in the sensor's body FRD frame, faulted (as they enter the chip's ADC/FIFO).
std_msgs/Header header
uint64 t0_ns                        # time of the first gyro sample [ns]
uint32 gyro_dt_ns                   # gyro sample period (125000 = 8 kHz) [ns]
uint32 accel_dt_ns                  # accel sample period (250000 = 4 kHz) [ns]
float32[] gyro_frd_radps            # N x 3, row major [rad/s]
float32[] accel_frd_mps2            # M x 3, row major [m/s^2]
float32 temp_degc                   # die temperature [degC]
