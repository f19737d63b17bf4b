"""Frame conventions: ``hil_common.frames``, re-exported here for the platform's models.

The implementation moved to hil_common so the device under test (hil_autopilot, which may import
only hil_common and hil_msgs) converts with the same code; every ``hil_dynamics.models.frames``
import keeps working.
"""

from __future__ import annotations

from hil_common.frames import (
    Q_ENU_NED,
    Q_FLU_FRD,
    FloatArray,
    dcm_to_quat,
    enu_to_ned,
    euler_to_quat,
    flu_to_frd,
    frd_to_flu,
    ned_to_enu,
    quat_conj,
    quat_mul,
    quat_ned_frd_to_enu_flu,
    quat_normalize,
    quat_rotate,
    quat_to_dcm,
    quat_to_euler,
    quat_to_yaw,
)

__all__ = [
    "Q_ENU_NED",
    "Q_FLU_FRD",
    "FloatArray",
    "dcm_to_quat",
    "enu_to_ned",
    "euler_to_quat",
    "flu_to_frd",
    "frd_to_flu",
    "ned_to_enu",
    "quat_conj",
    "quat_mul",
    "quat_ned_frd_to_enu_flu",
    "quat_normalize",
    "quat_rotate",
    "quat_to_dcm",
    "quat_to_euler",
    "quat_to_yaw",
]
