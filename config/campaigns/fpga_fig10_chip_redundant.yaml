# The sequel of FPGA paper Fig. 10: fpga_fig10_chip.yaml with a second ICM-20689 (imu1: its own chip
# on chip select 1 of the IMU SPI bus, its own noise seed). The same MISO open circuit on imu0 at 80 s:
# the estimator times imu0 out, the selector fails over to imu1's EKF (imu_failover in
# /hil/dut/events) and the mission goes on.
base: fpga_fig10_chip.yaml
name: fpga_fig10_chip_redundant
description: >-
  Fig. 10 on the chip path with two IMUs: the same faults on imu0; the autopilot fails over to imu1.
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  imu1: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
  baro0: {chip: ms5611, rate_hz: 50.0}
  gnss0: {chip: ublox_m8n, rate_hz: 5.0, fidelity: simple}
