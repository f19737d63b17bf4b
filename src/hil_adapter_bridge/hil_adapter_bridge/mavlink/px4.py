"""PX4's MAVLink HIL units and flags (simulator_mavlink), converted once, here, with named factors.

HIL_SENSOR (#107): accel m/s^2, gyro rad/s, mag gauss, all body FRD; abs_pressure hPa, pressure_alt
m, temperature degC; ``fields_updated`` groups count only when complete (PX4 tests
``(fields & GROUP) == GROUP``): accel 0x7, gyro 0x38, mag 0x1C0, baro 0x1A00 (abs_pressure bit 9 +
pressure_alt bit 11 + temperature bit 12), diff pressure 0x400. PX4 takes the temperature only with
a complete baro group. ``id`` 0 sets PX4's lockstep clock from ``time_usec``.
HIL_GPS (#113): lat/lon degE7, alt mm, eph/epv cm (PX4 reads them as cm -> m), vel and vn/ve/vd
cm/s, cog cdeg (65535 = unknown), fix_type 0/1 none, 2 = 2D, 3 = 3D.
HIL_ACTUATOR_CONTROLS (#93): controls[16] (motors 0..1, surfaces -1..1, all zero until armed),
mode bit 7 (128) = armed, flags bit 0 = lockstep.
Pure: plain numbers in, plain numbers out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "FIELDS_ACCEL",
    "FIELDS_BARO",
    "FIELDS_DIFF_PRESSURE",
    "FIELDS_GYRO",
    "FIELDS_MAG",
    "GAUSS_PER_T",
    "HPA_PER_PA",
    "MODE_FLAG_ARMED",
    "HilActuatorControls",
    "HilGps",
    "HilSensor",
    "hil_gps_from_fix",
    "pressure_altitude_m",
]

FIELDS_ACCEL = 0x0007
FIELDS_GYRO = 0x0038
FIELDS_MAG = 0x01C0
FIELDS_BARO = 0x1A00
FIELDS_DIFF_PRESSURE = 0x0400
MODE_FLAG_ARMED = 128
FLAG_LOCKSTEP = 1

GAUSS_PER_T = 1e4
HPA_PER_PA = 1e-2
DEGE7_PER_DEG = 1e7
MM_PER_M = 1e3
CM_PER_M = 1e2
CDEG_PER_DEG = 1e2
COG_UNKNOWN = 65535
COG_MIN_SPEED_MPS = 0.2  # below this ground speed the course is reported unknown

# ISA troposphere (ICAO): h = T0/L (1 - (p/p0)^(R L / g0))
_ISA_T0_K, _ISA_L_KPM, _ISA_P0_PA = 288.15, 0.0065, 101325.0
_ISA_EXP = 287.05287 * 0.0065 / 9.80665


def pressure_altitude_m(pressure_pa: float) -> float:
    """ISA pressure altitude [m] of a static pressure [Pa] (troposphere formula)."""
    if not pressure_pa > 0.0:
        return float("nan")
    return _ISA_T0_K / _ISA_L_KPM * (1.0 - (pressure_pa / _ISA_P0_PA) ** _ISA_EXP)


@dataclass
class HilSensor:
    """The content of one HIL_SENSOR message in PX4's units."""

    time_usec: int
    accel_frd_mps2: NDArray[np.float64]
    gyro_frd_radps: NDArray[np.float64]
    mag_frd_gauss: NDArray[np.float64]
    abs_pressure_hpa: float
    pressure_alt_m: float
    temperature_degc: float
    fields_updated: int
    sensor_id: int = 0

    def args(self) -> tuple:
        """Positional arguments of pymavlink's hil_sensor_encode (diff_pressure 0)."""
        a, g, m = self.accel_frd_mps2, self.gyro_frd_radps, self.mag_frd_gauss
        return (int(self.time_usec), float(a[0]), float(a[1]), float(a[2]), float(g[0]), float(g[1]),
                float(g[2]), float(m[0]), float(m[1]), float(m[2]), float(self.abs_pressure_hpa), 0.0,
                float(self.pressure_alt_m), float(self.temperature_degc), int(self.fields_updated),
                int(self.sensor_id))


@dataclass
class HilGps:
    """The content of one HIL_GPS message in PX4's units (integers as on the wire)."""

    time_usec: int
    fix_type: int
    lat_dege7: int
    lon_dege7: int
    alt_mm: int
    eph_cm: int
    epv_cm: int
    vel_cmps: int
    vn_cmps: int
    ve_cmps: int
    vd_cmps: int
    cog_cdeg: int
    satellites_visible: int
    gps_id: int = 0

    def args(self) -> tuple:
        """Positional arguments of pymavlink's hil_gps_encode (yaw 0 = not available)."""
        return (self.time_usec, self.fix_type, self.lat_dege7, self.lon_dege7, self.alt_mm, self.eph_cm,
                self.epv_cm, self.vel_cmps, self.vn_cmps, self.ve_cmps, self.vd_cmps, self.cog_cdeg,
                self.satellites_visible, self.gps_id, 0)


def _clip_int(x: float, lo: int, hi: int) -> int:
    """Round and saturate."""
    if math.isinf(x):
        return hi if x > 0 else lo
    return int(min(max(round(x), lo), hi))


def hil_gps_from_fix(t_ns: int, lat_deg: float, lon_deg: float, alt_m: float, vel_ned_mps: ArrayLike,
                     h_acc_m: float, v_acc_m: float, fix_type: int, satellites: int, gps_id: int = 0) -> HilGps:
    """HIL_GPS fields from a fix (WGS84 deg, altitude [m], NED velocity [m/s], 1-sigma accuracies).

    ``fix_type`` as hil_msgs/GnssStatus (0 none, 1 dead reckoning, 2 2D, 3 3D) -> MAVLink GPS_FIX_TYPE
    (1 no fix for none and dead reckoning, 2, 3). Unsigned fields saturate at 65535 (= unknown for
    eph/epv), velocities at +-32767 cm/s. The values are finite: a caller without fix passes what
    ``ubx.receiver_report`` makes of the epoch (the last fix's position, velocity 0).
    """
    v = np.asarray(vel_ned_mps, dtype=np.float64).reshape(3)
    speed = math.hypot(v[0], v[1])
    if speed >= COG_MIN_SPEED_MPS:
        cog = _clip_int((math.degrees(math.atan2(v[1], v[0])) % 360.0) * CDEG_PER_DEG, 0, 35999)
    else:
        cog = COG_UNKNOWN
    mav_fix = {0: 1, 1: 1, 2: 2, 3: 3}.get(int(fix_type), 1)
    return HilGps(
        time_usec=int(t_ns) // 1000, fix_type=mav_fix,
        lat_dege7=_clip_int(lat_deg * DEGE7_PER_DEG, -900_000_000, 900_000_000),
        lon_dege7=_clip_int(lon_deg * DEGE7_PER_DEG, -1_800_000_000, 1_800_000_000),
        alt_mm=_clip_int(alt_m * MM_PER_M, -(2**31), 2**31 - 1),
        eph_cm=_clip_int(h_acc_m * CM_PER_M, 0, 65535), epv_cm=_clip_int(v_acc_m * CM_PER_M, 0, 65535),
        vel_cmps=_clip_int(speed * CM_PER_M, 0, 65535),
        vn_cmps=_clip_int(v[0] * CM_PER_M, -32767, 32767), ve_cmps=_clip_int(v[1] * CM_PER_M, -32767, 32767),
        vd_cmps=_clip_int(v[2] * CM_PER_M, -32767, 32767), cog_cdeg=cog,
        satellites_visible=_clip_int(satellites, 0, 255), gps_id=int(gps_id))


@dataclass(frozen=True)
class HilActuatorControls:
    """One HIL_ACTUATOR_CONTROLS as the bridge uses it."""

    time_usec: int
    controls: tuple[float, ...]
    armed: bool
    lockstep: bool

    @classmethod
    def from_fields(cls, time_usec: int, controls: ArrayLike, mode: int, flags: int,
                    n_channels: int = 16) -> HilActuatorControls:
        c = np.nan_to_num(np.asarray(controls, dtype=np.float64)[:n_channels], nan=0.0)
        return cls(int(time_usec), tuple(float(x) for x in np.clip(c, -1.0, 1.0)),
                   bool(mode & MODE_FLAG_ARMED), bool(flags & FLAG_LOCKSTEP))
