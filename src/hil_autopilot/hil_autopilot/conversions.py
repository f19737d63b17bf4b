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

The outputs' field values (``estimate_fields``, ``status_fields``, ``event_fields``,
``command_fields``: plain numbers keyed by message field name, headers aside) are built here once,
for the node's rclpy messages and for the offline runner's bag (hil_campaigns.closedloop), so both
publish the same /hil/actuators and /hil/dut/* payloads. ``lockstep`` is True in both: the offline
bag records what the node sends in lockstep (it answers every step only after its samples).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_common.frames import flu_to_frd, ned_to_enu, quat_ned_frd_to_enu_flu, quat_to_dcm
from hil_common.stamps import stamp_to_ns

__all__ = [
    "GAUSS_PER_TESLA",
    "baro_from_msg",
    "gnss_from_msgs",
    "imu_from_msg",
    "imu_inputs",
    "mag_from_msg",
    "mag_inputs",
    "ESTIMATE_CHILD_FRAME",
    "ESTIMATE_FRAME",
    "SOURCE_EXTERNAL",
    "command_fields",
    "estimate_fields",
    "event_fields",
    "odometry_fields",
    "status_fields",
]

GAUSS_PER_TESLA = 1.0e4
ESTIMATE_FRAME = "map"  # nav_msgs/Odometry header.frame_id: the pose in map ENU (REP-103)
ESTIMATE_CHILD_FRAME = "base_link"  # child_frame_id: the twist in base_link FLU (as nav_msgs/Odometry says)
SOURCE_EXTERNAL = 3  # hil_msgs/ActuatorCommand.SOURCE_EXTERNAL: a device under test wrote the command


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
            "eph_m": float(status.h_acc_m), "epv_m": float(status.v_acc_m), "sacc_mps": float(status.s_acc_mps),
            "num_sats": int(status.satellites_used)}


def odometry_fields(pos_ned_m: NDArray[np.float64], vel_ned_mps: NDArray[np.float64],
                    quat_wxyz: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                             NDArray[np.float64]]:
    """(position ENU, velocity ENU, quaternion xyzw FLU->ENU) of an NED/FRD estimate (nav_msgs/Odometry
    as REP-103 wants it: pose in the map frame ENU, orientation of base_link FLU; w >= 0)."""
    w, x, y, z = quat_ned_frd_to_enu_flu(quat_wxyz)
    return ned_to_enu(pos_ned_m), ned_to_enu(vel_ned_mps), np.array([x, y, z, w])


def estimate_fields(e: Any) -> dict[str, Any]:
    """nav_msgs/Odometry field values of an ``Estimate``: ``frame_id`` (map, ENU), ``child_frame_id``
    (base_link, FLU), ``position`` (3,) ENU, ``orientation`` (x, y, z, w) FLU->ENU, ``linear`` (3,) the
    velocity in base_link FLU, ``pose_covariance`` and ``twist_covariance`` (36,) row-major.

    Covariances: the EKF's diagonal (dtheta_ned, dv_ned, dp_ned, ...) with NED -> ENU swapping north
    and east; the velocity variances are the world axes' (a small-tilt approximation in base_link);
    the angular rate is not estimated (its first variance -1)."""
    pos, vel, q = odometry_fields(e.pos_ned_m, e.vel_ned_mps, e.quat_wxyz)
    v_flu = quat_to_dcm([q[3], q[0], q[1], q[2]]).T @ vel  # R(q_enu_flu)^T v_enu
    c = e.cov_diag
    pc = [0.0] * 36
    for k, var in enumerate((c[7], c[6], c[8], c[1], c[0], c[2])):
        pc[7 * k] = float(var)
    tc = [0.0] * 36
    for k, var in enumerate((c[4], c[3], c[5])):
        tc[7 * k] = float(var)
    tc[21] = -1.0
    return {"frame_id": ESTIMATE_FRAME, "child_frame_id": ESTIMATE_CHILD_FRAME,
            "position": tuple(float(x) for x in pos), "orientation": tuple(float(x) for x in q),
            "linear": tuple(float(x) for x in v_flu), "pose_covariance": pc, "twist_covariance": tc}


def status_fields(st: Any) -> dict[str, Any]:
    """hil_msgs/EstimatorStatus field values (all but the header, whose frame_id is '') of an
    ``EstimatorStatus``."""
    return {"t_ns": max(int(st.t_ns), 0), "instance": int(st.instance), "selected": int(st.selected),
            "innov_vel_ned_mps": [float(x) for x in st.innov_vel_ned_mps],
            "innov_pos_ne_m": [float(x) for x in st.innov_pos_ne_m], "innov_hgt_m": float(st.innov_hgt_m),
            "innov_heading_rad": float(st.innov_heading_rad), "test_ratio_vel": float(st.test_ratio_vel),
            "test_ratio_pos": float(st.test_ratio_pos), "test_ratio_hgt": float(st.test_ratio_hgt),
            "test_ratio_heading": float(st.test_ratio_heading),
            "combined_test_ratio": float(st.combined_test_ratio), "fault_flags": int(st.fault_flags),
            "control_mode_flags": int(st.control_mode_flags),
            "solution_status_flags": int(st.solution_status_flags),
            "imu_consistency_gyro_radps": float(st.imu_consistency_gyro_radps),
            "imu_consistency_accel_mps2": float(st.imu_consistency_accel_mps2),
            "fault_names": list(st.fault_names), "mode": str(st.mode), "armed": bool(st.armed)}


def event_fields(ev: Any) -> dict[str, Any]:
    """hil_msgs/AutopilotEvent field values of an ``Event`` (t_ns >= 0, instance within int16)."""
    return {"t_ns": max(int(ev.t_ns), 0), "kind": str(ev.kind), "reason": str(ev.reason),
            "instance": max(-1, min(int(ev.instance), 32767)), "value": float(ev.value)}


def command_fields(t_ns: int, controls: Any, armed: bool) -> dict[str, Any]:
    """hil_msgs/ActuatorCommand field values of one command (the node's, answering step ``t_ns``)."""
    return {"t_ns": int(t_ns), "controls": [float(x) for x in controls], "armed": bool(armed),
            "source": SOURCE_EXTERNAL, "lockstep": True}
