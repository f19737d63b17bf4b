"""The bridge's input records: faulted sensor samples in the sensor body frame (FRD), SI units.

``conversions`` builds them from the ROS messages (sensor_msgs in FLU are turned to FRD there, once);
the FPGA feeder and the MAVLink HIL core read them. GNSS solutions use the chip emulator's own
record, ``hil_adapter_bridge.chips.ubx.GnssSolution``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hil_adapter_bridge.errors import BridgeError

__all__ = ["BaroSample", "ImuChunk", "MagSample"]


@dataclass(frozen=True)
class ImuChunk:
    """Chip-rate IMU content (hil_msgs/ImuBatch) or one sample: gyro (N, 3) [rad/s] every
    ``gyro_dt_ns`` and accel (M, 3) [m/s^2] every ``accel_dt_ns``, both from ``t0_ns``."""

    t0_ns: int
    gyro_dt_ns: int
    accel_dt_ns: int
    gyro_frd_radps: NDArray[np.float64]
    accel_frd_mps2: NDArray[np.float64]
    temp_degc: float

    def __post_init__(self) -> None:
        g = np.asarray(self.gyro_frd_radps, dtype=np.float64).reshape(-1, 3)
        a = np.asarray(self.accel_frd_mps2, dtype=np.float64).reshape(-1, 3)
        if len(g) == 0 or len(a) == 0:
            raise BridgeError("ImuChunk: gyro_frd_radps and accel_frd_mps2 need at least one sample each")
        if self.gyro_dt_ns <= 0 or self.accel_dt_ns <= 0:
            raise BridgeError(f"ImuChunk: gyro_dt_ns/accel_dt_ns = {self.gyro_dt_ns}/{self.accel_dt_ns} "
                              "not allowed (allowed: > 0 ns)")
        object.__setattr__(self, "gyro_frd_radps", g)
        object.__setattr__(self, "accel_frd_mps2", a)

    @property
    def last_t_ns(self) -> int:
        """Time of the newest sample of the chunk (gyro or accel)."""
        return max(self.t0_ns + (len(self.gyro_frd_radps) - 1) * self.gyro_dt_ns,
                   self.t0_ns + (len(self.accel_frd_mps2) - 1) * self.accel_dt_ns)


@dataclass(frozen=True)
class MagSample:
    """One magnetometer sample: field (3,) [T] in the sensor's FRD axes, die temperature [degC]."""

    t_ns: int
    mag_frd_t: NDArray[np.float64]
    temp_degc: float = 25.0


@dataclass(frozen=True)
class BaroSample:
    """One barometer sample: static pressure [Pa] and temperature [degC]."""

    t_ns: int
    pressure_pa: float
    temp_degc: float
