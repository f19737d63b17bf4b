# FPGA paper Fig. 10 on the chip path: the campaign of fpga_fig10.yaml (waypoint mission, accel noise
# 30-60 s, SPI MISO open circuit on the IMU from 80 s on), flown by the reference autopilot reading
# its chips through its drivers (dut path chip). The open MISO line reads all zeros: the ICM-20689
# driver's register read-back fails, it resets the chip every 100 ms and delivers no sample, the
# estimator times the IMU out, and with one IMU nothing is left to fly on: the vehicle is lost
# (outcome crashed). The sibling fpga_fig10_chip_redundant.yaml adds a second IMU.
base: fpga_fig10.yaml
name: fpga_fig10_chip
description: >-
  Fig. 10 on the chip path: accel noise 30-60 s, then SPI MISO open on the only IMU from 80 s on.
dut: {name: reference, path: chip}
