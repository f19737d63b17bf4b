# TDK InvenSense ICM-20689 6-axis IMU as configured by PX4 on the Pixhawk 4 (FPGA paper section 4.3).
# Every number: {value, unit, source}. Units are converted to SI by the loader
# (hil_sensors.models.config); allowed spellings are listed in src/hil_sensors/README.md.
# Datasheet = ICM-20689 datasheet DS-000143. Values marked "estimate" are not in the datasheet
# (a consumer datasheet gives tolerances, not run-to-run or Gauss-Markov statistics); they are
# chosen inside the datasheet limits and in line with the peers in reference/peers.md.
chip: icm20689
kind: imu
description: ICM-20689 accel + gyro, +-16 g / +-2000 dps, FIFO 8 kHz gyro / 4 kHz accel (PX4 settings)
rate:
  value: 1000
  unit: Hz
  source: "issue 4: chip-rate samples delivered in 1 kHz batches / published at 1 kHz"
lever_arm:
  value: [0.0, 0.0, 0.0]
  unit: m
  source: "vehicle-specific mounting (FPGA paper eq. 11 d); set per airframe"
temperature:
  self_heating: {value: 5.0, unit: K, source: "estimate: die above ambient on a running Pixhawk 4 board"}
  time_constant: {value: 60.0, unit: s, source: "estimate: thermal lag of the board (FPGA paper Fig. 8a shape)"}
  noise: {value: 0.01, unit: K, source: "estimate: temperature sensor noise"}
  lsb: {value: 0.0030599755, unit: K, source: "chips.md: degC = TEMP_OUT/326.8 + 25 (datasheet TEMP_OUT register)"}
gyro:
  odr: {value: 8000, unit: Hz, source: "chips.md: gyro runs at 8 kHz (CONFIG 0x1A = 0x47, FCHOICE_B = 0)"}
  dynamics:
    model: second_order
    natural_frequency: {value: 3281, unit: Hz, source: "datasheet CONFIG register table: DLPF_CFG = 7 -> 3281 Hz bandwidth at 8 kHz"}
    damping_ratio: {value: 0.707, unit: "1", source: "estimate: Butterworth-like DLPF, -3 dB at the natural frequency"}
    delay: {value: 0.0001, unit: s, source: "datasheet CONFIG table delay 0.17 ms minus the 2nd-order group delay (0.07 ms)"}
  scale_factor: {value: [1.002, 0.998, 1.001], unit: "1", source: "a part within the datasheet sensitivity scale factor tolerance (component level)"}
  misalignment: {value: [0.002, -0.001, 0.0015, 0.001, -0.002, 0.001], unit: rad, source: "a part within the datasheet cross-axis sensitivity (+-2 %)"}
  scale_temp_coeff: {value: 0.02, unit: "%/K", source: "a part within the datasheet sensitivity change vs. temperature"}
  scale_reference_temp: {value: 25.0, unit: degC, source: "datasheet specifications at TA = 25 degC"}
  bias_turn_on_sigma: {value: 0.05, unit: deg/s, source: "estimate: run-to-run residual (the datasheet gives only the initial ZRO tolerance)"}
  bias_gm_sigma: {value: 0.01, unit: deg/s, source: "estimate (peers.md: AirSim MPU-6000 bias stability 4.6 deg/h at tau 500 s)"}
  bias_gm_tau: {value: 500.0, unit: s, source: "peers.md: AirSim gyro bias correlation time 500 s"}
  bias_temp_coeff: {value: [0.01, -0.008, 0.012], unit: deg/s/K, source: "a part within the datasheet ZRO variation over temperature"}
  bias_reference_temp: {value: 25.0, unit: degC, source: "datasheet specifications at TA = 25 degC"}
  noise_density: {value: 0.008, unit: deg/s/sqrt(Hz), source: "datasheet gyroscope rate noise spectral density (typ.)"}
  full_scale: {value: [-2000.0, 1999.93896484375], unit: deg/s, source: "GYRO_CONFIG = 0x18 (+-2000 dps), int16 range -32768..32767 LSB (chips.md)"}
  lsb: {value: 0.06103515625, unit: deg/s, source: "chips.md: 32768/2000 LSB per deg/s (PX4 scale)"}
accel:
  odr: {value: 4000, unit: Hz, source: "chips.md: accel runs at 4 kHz (ACCEL_CONFIG2 = 0x08, ACCEL_FCHOICE_B = 1)"}
  dynamics:
    model: second_order
    natural_frequency: {value: 1046, unit: Hz, source: "datasheet ACCEL_CONFIG2 table: ACCEL_FCHOICE_B = 1 -> 1046 Hz bandwidth at 4 kHz"}
    damping_ratio: {value: 0.707, unit: "1", source: "estimate: Butterworth-like DLPF, -3 dB at the natural frequency"}
    delay: {value: 0.000288, unit: s, source: "datasheet ACCEL_CONFIG2 table delay 0.503 ms minus the 2nd-order group delay (0.215 ms)"}
  scale_factor: {value: [0.998, 1.003, 1.001], unit: "1", source: "a part within the datasheet initial sensitivity tolerance"}
  misalignment: {value: [-0.0015, 0.001, 0.002, -0.001, 0.0015, -0.002], unit: rad, source: "a part within the datasheet cross-axis sensitivity (+-2 %)"}
  scale_temp_coeff: {value: 0.026, unit: "%/K", source: "datasheet sensitivity change vs. temperature (family value +-0.026 %/degC)"}
  scale_reference_temp: {value: 25.0, unit: degC, source: "datasheet specifications at TA = 25 degC"}
  bias_turn_on_sigma: {value: 5.0, unit: mg, source: "estimate: run-to-run residual (the datasheet gives only the initial zero-g tolerance)"}
  bias_gm_sigma: {value: 0.5, unit: mg, source: "estimate (peers.md: AirSim accel bias 36 ug, PX4 Gazebo bias GM processes)"}
  bias_gm_tau: {value: 300.0, unit: s, source: "peers.md: PX4 Gazebo accel bias correlation time 300 s"}
  bias_temp_coeff: {value: [0.5, -0.4, 0.8], unit: mg/K, source: "a part within the datasheet zero-g level change vs. temperature; FPGA paper Fig. 8 drift 17-50 degC"}
  bias_reference_temp: {value: 25.0, unit: degC, source: "datasheet specifications at TA = 25 degC"}
  noise_density: {value: 100.0, unit: ug/sqrt(Hz), source: "datasheet accelerometer noise power spectral density (typ.)"}
  full_scale: {value: [-16.0, 15.99951171875], unit: g, source: "ACCEL_CONFIG = 0x18 (+-16 g), int16 range -32768..32767 LSB (chips.md)"}
  lsb: {value: 0.00048828125, unit: g, source: "chips.md: 2048 LSB/g at +-16 g"}
