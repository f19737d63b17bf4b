"""hil_sensors: measurement models of the Pixhawk 4 sensor set and one ROS 2 node per sensor.

``models`` (pure: chain stages, IMU, magnetometer, barometer, GNSS receivers, chip-file loader),
``nodes`` (thin ROS shells), ``conversions`` (samples <-> messages), ``tools`` (fit-noise).
"""

__all__ = ["errors"]
