"""Autopilot events (the decisions of estimator, selector, failsafes and mission) as readable records.

The compiled core writes rows ``[t_ns, kind, reason, instance, value]``; ``Event.from_row`` names
them. ``value`` is the figure that triggered the decision (test ratio, tilt in deg, accel in
m/s^2, the previous instance of a switch, the flags word of an EKF flag event).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hil_autopilot.models import core as C

__all__ = ["EKF_FLAG_NAMES", "EVENT_KINDS", "MODE_NAMES", "Event", "flag_names"]

EVENT_KINDS = {
    C.EV_ARMED: "armed", C.EV_DISARMED: "disarmed", C.EV_ALIGNED: "aligned", C.EV_GPS_AID: "gnss_aiding_started",
    C.EV_EKF_FLAG: "ekf_flag", C.EV_EKF_RESET: "ekf_reset", C.EV_IMU_FAILOVER: "imu_failover",
    C.EV_SENSOR_SWITCH: "sensor_switch", C.EV_FS_ESTIMATOR: "failsafe_estimator", C.EV_FS_GNSS: "failsafe_gnss_loss",
    C.EV_FS_CRASH: "failsafe_motor_cut", C.EV_MISSION_ITEM: "mission_item", C.EV_LANDED: "landed",
    C.EV_MODE: "mode",
}
MODE_NAMES = {C.MODE_WAIT: "wait", C.MODE_MISSION: "mission", C.MODE_LAND: "land", C.MODE_DESCEND: "descend",
              C.MODE_ALTHOLD: "altitude_hold", C.MODE_CUT: "motor_cut", C.MODE_LANDED: "landed"}
EKF_FLAG_NAMES = ("reject_gnss_vel", "reject_gnss_pos", "reject_baro_hgt", "reject_mag_heading", "imu_timeout",
                  "imu_stuck", "imu_inconsistent", "gnss_timeout", "baro_timeout", "mag_timeout", "numerical_error",
                  "mag_field_disturbed", "bad_accel_vertical", "not_aligned")
_SENSOR = {C.S_IMU: "imu", C.S_MAG: "mag", C.S_BARO: "baro", C.S_GNSS: "gnss"}
_ITEM = {C.ITEM_HOLD: "hold", C.ITEM_GOTO: "goto", C.ITEM_ORBIT: "orbit", C.ITEM_TAKEOFF: "takeoff",
         C.ITEM_LAND: "land"}
_REASONS: dict[int, dict[int, str]] = {
    C.EV_ARMED: {0: "auto-arm: estimator aligned with a position fix", 1: "airborne start"},
    C.EV_DISARMED: {0: "landed", 2: "motor cut"},
    C.EV_ALIGNED: {0: "on-ground alignment: tilt from accel, yaw from mag",
                   1: "on-ground alignment: tilt from accel, no magnetometer: yaw 0 (1 rad SD)"},
    C.EV_GPS_AID: {0: "first usable GNSS fix: position and velocity initialised"},
    C.EV_EKF_RESET: {0: "GNSS position rejected too long: reset to GNSS", 1: "numerical error: state reset"},
    C.EV_IMU_FAILOVER: {0: "selected instance failed (IMU timeout/stuck/numerical)",
                        1: "another instance's test ratios are better", 2: "selected IMU inconsistent with the others"},
    C.EV_FS_ESTIMATOR: {0: "IMU data missing", 1: "IMU data stuck", 2: "estimator numerical error",
                        3: "velocity/height test ratio above the limit", 4: "vertical accel fault signature"},
    C.EV_FS_GNSS: {0: "no GNSS position fused within the timeout", 1: "GNSS position rejected too long"},
    C.EV_FS_CRASH: {0: "tilt above the limit", 1: "impact acceleration"},
    C.EV_LANDED: {0: "land detected"},
}


def flag_names(flags: int) -> list[str]:
    """Names of the set bits of an estimator fault-flags word."""
    return [n for b, n in enumerate(EKF_FLAG_NAMES) if int(flags) & (1 << b)]


@dataclass(frozen=True)
class Event:
    t_ns: int
    kind: str
    reason: str
    instance: int
    value: float

    @classmethod
    def from_row(cls, row: NDArray[np.float64]) -> Event:
        kind, code = int(row[1]), int(row[2])
        if kind == C.EV_EKF_FLAG:
            text = EKF_FLAG_NAMES[code] if code < len(EKF_FLAG_NAMES) else f"bit {code}"
        elif kind == C.EV_SENSOR_SWITCH:
            text = f"{_SENSOR.get(code, code)} instance {int(row[3])} (was {int(row[4])})"
        elif kind == C.EV_MISSION_ITEM:
            text = f"item {int(row[3])}: {_ITEM.get(code, code)}"
        elif kind == C.EV_MODE:
            text = MODE_NAMES.get(code, str(code))
        else:
            text = _REASONS.get(kind, {}).get(code, f"code {code}")
        return cls(int(row[0]), EVENT_KINDS.get(kind, f"kind {kind}"), text, int(row[3]), float(row[4]))
