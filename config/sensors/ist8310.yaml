# iSentek IST8310 3-axis magnetometer (Pixhawk 4 GPS module), PX4 settings: 16-bit output,
# 16x averaging, single measurements every 20 ms. Every number: {value, unit, source}.
# Hard and soft iron are properties of the vehicle, not of the chip: set them per airframe.
chip: ist8310
kind: mag
description: IST8310 magnetometer, 16-bit mode (1320 LSB/gauss), polled at 50 Hz by PX4
rate:
  value: 50
  unit: Hz
  source: "chips.md: PX4 writes CNTL1 = 0x01, waits 20 ms, reads (50 Hz)"
temperature:
  self_heating: {value: 2.0, unit: K, source: "estimate: GPS-mast module, small self-heating"}
  time_constant: {value: 120.0, unit: s, source: "estimate: thermal lag of the module"}
mag:
  dynamics:
    model: static
    delay: {value: 0.0, unit: s, source: "single-measurement mode: the sample is taken when the driver triggers it"}
  scale_factor: {value: [1.01, 0.99, 1.005], unit: "1", source: "estimate: a part within the IST8310 datasheet sensitivity tolerance"}
  misalignment: {value: [0.005, -0.003, 0.004, 0.002, -0.004, 0.003], unit: rad, source: "estimate: cross-axis sensitivity of a Hall/AMR chip"}
  soft_iron: {value: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], unit: "1", source: "vehicle-specific (FPGA paper eq. 13 C_m); identity = no soft iron"}
  bias_fixed: {value: [0.0, 0.0, 0.0], unit: uT, source: "hard iron, vehicle-specific; set per airframe"}
  bias_turn_on_sigma: {value: 0.3, unit: uT, source: "estimate: offset after the chip's set/reset"}
  bias_temp_coeff: {value: [0.02, -0.02, 0.03], unit: uT/K, source: "estimate: offset drift vs. temperature"}
  noise_density: {value: 0.4, unit: mG/sqrt(Hz), source: "peers.md: PX4 Gazebo magnetometer noise 4e-4 gauss/sqrt(Hz)"}
  full_scale: {value: [[-1600, 1600], [-1600, 1600], [-2500, 2500]], unit: uT, source: "IST8310 datasheet dynamic range +-1600 uT (x, y), +-2500 uT (z)"}
  lsb: {value: 0.00075757576, unit: gauss, source: "chips.md: 16-bit mode 1320 LSB/gauss (PX4)"}
