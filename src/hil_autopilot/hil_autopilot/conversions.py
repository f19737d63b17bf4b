"""The autopilot's side of the ROS interface: sensor messages in, commands and telemetry out.

This is the one place where the device under test meets ROS messages, as a real autopilot's ROS
bridge (PX4's uXRCE-DDS client, a companion computer) would be. Inputs are REP-103 (FLU body, ENU
world, tesla, Pa, degrees) and are turned into what the autopilot's core takes (FRD body, NED world,
gauss); outputs go back the other way. The flips FLU <-> FRD and ENU <-> NED (sign changes and swaps, exact
in floating point) and the attitude conversion are hil_common.frames', as the platform's.

``gnss_from_msgs`` builds one GNSS epoch from the NavSatFix, the velocity TwistWithCovarianceStamped
(absent without a fix) and the hil_msgs/GnssStatus of one solution, as a u-blox driver reports it:
fix type, position, NED velocity, the receiver's own accuracy estimates and satellites used. A
no-fix epoch is passed on (fix type 0, NaN position): the estimator times the GNSS out itself.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_common.frames import flu_to_frd, ned_to_enu, quat_ned_frd_to_enu_flu
from hil_common.stamps import stamp_to_ns

__all__ = [
    "GAUSS_PER_TESLA",
    "baro_from_msg",
    "gnss_from_msgs",
    "imu_from_msg",
    "imu_inputs",
    "mag_from_msg",
    "mag_inputs",
    "odometry_fields",
]

GAUSS_PER_TESLA = 1.0e4


def _f32(x: float) -> float:
    """A float32 message field's value as it arrives (rounding an arrived value changes nothing)."""
    return float(np.float32(x))


def imu_inputs(gyro_flu_radps: Any, accel_flu_mps2: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(gyro_frd_radps, accel_frd_mps2)`` of sensor_msgs/Imu field values ``(3,)`` or ``(N, 3)`` (NaN: not
    delivered): what the node takes from each message and the offline runner from the message columns."""
    return flu_to_frd(gyro_flu_radps), flu_to_frd(accel_flu_mps2)


def mag_inputs(mag_flu_t: Any) -> NDArray[np.float64]:
    """``mag_frd_gauss`` of sensor_msgs/MagneticField values [T, FLU], ``(3,)`` or ``(N, 3)``."""
    return flu_to_frd(mag_flu_t) * GAUSS_PER_TESLA


def imu_from_msg(msg: Any) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """``(t_ns, gyro_frd_radps, accel_frd_mps2)`` of a sensor_msgs/Imu (NaN parts: not delivered)."""
    w, a = msg.angular_velocity, msg.linear_acceleration
    return (stamp_to_ns(msg.header.stamp), *imu_inputs([w.x, w.y, w.z], [a.x, a.y, a.z]))


def mag_from_msg(msg: Any) -> tuple[int, NDArray[np.float64]]:
    """``(t_ns, mag_frd_gauss)`` of a sensor_msgs/MagneticField [T, FLU]."""
    m = msg.magnetic_field
    return stamp_to_ns(msg.header.stamp), mag_inputs([m.x, m.y, m.z])


def baro_from_msg(pressure: Any, temp_degc: float) -> tuple[int, float, float]:
    """``(t_ns, pressure_pa, temp_degc)`` of a sensor_msgs/FluidPressure and the last temperature."""
    return stamp_to_ns(pressure.header.stamp), float(pressure.fluid_pressure), float(temp_degc)


def gnss_from_msgs(fix: Any | None, vel: Any | None, status: Any) -> dict[str, Any] | None:
    """The keyword arguments of ``ReferenceAutopilot.push_gnss`` for one solution, or None when the
    receiver delivered nothing (no NavSatFix: the faults dropped the epoch)."""
    if fix is None:
        return None
    fix_type = int(status.fix_type)
    if vel is not None:
        v = vel.twist.twist.linear
        vel_ned = (float(v.y), float(v.x), -float(v.z))
    else:
        vel_ned = (math.nan, math.nan, math.nan)
    return {"t_ns": stamp_to_ns(fix.header.stamp), "fix_type": fix_type, "lat_deg": float(fix.latitude),
            "lon_deg": float(fix.longitude), "alt_m": float(fix.altitude), "vel_ned_mps": vel_ned,
            # float32 on the wire: rounded here too, so a message built in-process gives the same numbers
            "eph_m": _f32(status.h_acc_m), "epv_m": _f32(status.v_acc_m), "sacc_mps": _f32(status.s_acc_mps),
            "num_sats": int(status.satellites_used)}


def odometry_fields(pos_ned_m: NDArray[np.float64], vel_ned_mps: NDArray[np.float64],
                    quat_wxyz: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                             NDArray[np.float64]]:
    """(position ENU, velocity ENU, quaternion xyzw FLU->ENU) of an NED/FRD estimate (nav_msgs/Odometry
    as REP-103 wants it: pose in the map frame ENU, orientation of base_link FLU; w >= 0)."""
    w, x, y, z = quat_ned_frd_to_enu_flu(quat_wxyz)
    return ned_to_enu(pos_ned_m), ned_to_enu(vel_ned_mps), np.array([x, y, z, w])
