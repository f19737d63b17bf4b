"""The one place where hil_adapter_bridge data meets ROS messages.

Sensor topics (REP-103: sensor_msgs in FLU, velocities in ENU) become the bridge's records in the
sensor body frame FRD / NED (``link.samples``, ``chips.ubx.GnssSolution``) here, once, with the
frames module of hil_dynamics. ``hil_msgs/ImuBatch`` is already FRD. Samples a fault did not deliver
(NaN in an ImuBatch) are held at the previous sample of the series, as the chip's sampling would.
Stamps: ``header.stamp`` is sim time since campaign start (the graph runs on /clock), in ns.
Outgoing: ``RawFrameRecord`` -> ``hil_msgs/RawFrame``; actuator outputs -> ``hil_msgs/ActuatorCommand``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import TwistWithCovarianceStamped
from sensor_msgs.msg import FluidPressure, Imu, MagneticField, NavSatFix

from hil_adapter_bridge.buses.faults import RawFrameRecord
from hil_adapter_bridge.chips.ubx import GnssSolution
from hil_adapter_bridge.link.samples import BaroSample, ImuChunk, MagSample
from hil_common.stamps import stamp_from_ns, stamp_to_ns
from hil_dynamics.models.frames import enu_to_ned, flu_to_frd
from hil_msgs.msg import ActuatorCommand, GnssStatus, ImuBatch, RawFrame

__all__ = [
    "actuator_command_msg",
    "baro_sample",
    "gnss_solution",
    "imu_chunk_from_batch",
    "imu_chunk_from_imu",
    "mag_sample",
    "raw_frame_msg",
    "stamp_from_ns",
    "stamp_to_ns",
]

_FIX_UBX = {GnssStatus.FIX_NONE: 0, GnssStatus.FIX_DEAD_RECKONING: 1, GnssStatus.FIX_2D: 2, GnssStatus.FIX_3D: 3}




def _hold_nan(x: np.ndarray) -> np.ndarray | None:
    """Rows with NaN take the previous valid row; None when no row is valid."""
    ok = np.all(np.isfinite(x), axis=1)
    if not ok.any():
        return None
    if ok.all():
        return x
    idx = np.where(ok, np.arange(len(x)), 0)
    np.maximum.accumulate(idx, out=idx)
    first = int(np.argmax(ok))
    idx[:first] = first
    return x[idx]


def imu_chunk_from_batch(msg: ImuBatch) -> ImuChunk | None:
    """ImuBatch (FRD chip-rate samples) -> ImuChunk; None when nothing in it was delivered."""
    g = np.asarray(msg.gyro_frd_radps, dtype=np.float64).reshape(-1, 3)
    a = np.asarray(msg.accel_frd_mps2, dtype=np.float64).reshape(-1, 3)
    if len(g) == 0 or len(a) == 0:
        return None
    g2, a2 = _hold_nan(g), _hold_nan(a)
    if g2 is None and a2 is None:
        return None
    if g2 is None:
        g2 = np.zeros_like(g)
    if a2 is None:
        a2 = np.zeros_like(a)
    temp = float(msg.temp_degc) if math.isfinite(msg.temp_degc) else 25.0
    return ImuChunk(int(msg.t0_ns), int(msg.gyro_dt_ns) or 125_000, int(msg.accel_dt_ns) or 250_000, g2, a2, temp)


def imu_chunk_from_imu(msg: Imu, temp_degc: float = 25.0, dt_ns: int = 1_000_000) -> ImuChunk | None:
    """sensor_msgs/Imu (FLU) -> a one-sample ImuChunk in FRD (held for ``dt_ns``)."""
    g = np.array([msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z], dtype=np.float64)
    a = np.array([msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z],
                 dtype=np.float64)
    if not (np.all(np.isfinite(g)) or np.all(np.isfinite(a))):
        return None
    g = np.nan_to_num(flu_to_frd(g))
    a = np.nan_to_num(flu_to_frd(a))
    return ImuChunk(stamp_to_ns(msg.header.stamp), dt_ns, dt_ns, g[None, :], a[None, :], float(temp_degc))


def mag_sample(msg: MagneticField, temp_degc: float = 25.0) -> MagSample | None:
    m = np.array([msg.magnetic_field.x, msg.magnetic_field.y, msg.magnetic_field.z], dtype=np.float64)
    if not np.all(np.isfinite(m)):
        return None
    return MagSample(stamp_to_ns(msg.header.stamp), flu_to_frd(m), float(temp_degc))


def baro_sample(msg: FluidPressure, temp_degc: float = 20.0) -> BaroSample | None:
    if not math.isfinite(msg.fluid_pressure):
        return None
    return BaroSample(stamp_to_ns(msg.header.stamp), float(msg.fluid_pressure), float(temp_degc))


def gnss_solution(status: GnssStatus, fix: NavSatFix | None, vel: TwistWithCovarianceStamped | None,
                  geoid_sep_m: float = 0.0) -> GnssSolution:
    """One receiver solution from the three GNSS topics of one epoch (fix and vel may be missing:
    no fix). Altitude of NavSatFix is ellipsoidal; ``hmsl = alt - geoid_sep_m``."""
    t_ns = int(status.t_ns) if status.t_ns else stamp_to_ns(status.header.stamp)
    fix_type = _FIX_UBX.get(int(status.fix_type), 0) if fix is not None else 0
    lat = float(fix.latitude) if fix is not None else 0.0
    lon = float(fix.longitude) if fix is not None else 0.0
    alt = float(fix.altitude) if fix is not None else 0.0
    if not (math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt)):
        fix_type, lat, lon, alt = 0, 0.0, 0.0, 0.0  # an epoch without fix (NaN position): no fix
    v_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
    if vel is not None:
        v = vel.twist.twist.linear
        n, e, d = (float(x) for x in enu_to_ned([v.x, v.y, v.z]))
        if math.isfinite(n) and math.isfinite(e) and math.isfinite(d):
            v_ned = (n, e, d)

    def fin(x: float, default: float) -> float:
        return float(x) if math.isfinite(x) and x > 0 else default

    return GnssSolution(
        t_ns=t_ns, lat_deg=lat, lon_deg=lon, height_m=alt, hmsl_m=alt - geoid_sep_m, vel_ned_mps=v_ned,
        fix_type=fix_type, fix_ok=fix_type >= 2, num_sv=int(status.satellites_used),
        h_acc_m=fin(status.h_acc_m, 99.0), v_acc_m=fin(status.v_acc_m, 99.0), s_acc_mps=fin(status.s_acc_mps, 9.0),
        gdop=fin(status.gdop, 99.0), pdop=fin(status.pdop, 99.0), tdop=fin(status.tdop, 99.0),
        vdop=fin(status.vdop, 99.0), hdop=fin(status.hdop, 99.0),
        ndop=fin(status.hdop, 99.0) / math.sqrt(2.0), edop=fin(status.hdop, 99.0) / math.sqrt(2.0),
        sv_gnss_id=np.zeros(len(status.sv_prn), dtype=np.uint8), sv_id=np.asarray(status.sv_prn, dtype=np.uint8),
        sv_cno_dbhz=np.asarray(status.sv_cn0_dbhz, dtype=np.float64),
        sv_elev_deg=np.asarray(status.sv_elevation_deg, dtype=np.float64),
        sv_azim_deg=np.asarray(status.sv_azimuth_deg, dtype=np.float64),
        sv_used=np.asarray(status.sv_used, dtype=bool), sv_pr_res_m=np.zeros(len(status.sv_prn)))


def raw_frame_msg(rec: RawFrameRecord) -> RawFrame:
    m = RawFrame()
    m.header.stamp = stamp_from_ns(rec.t_ns)
    m.header.frame_id = rec.chip
    m.t_ns = max(int(rec.t_ns), 0)
    m.chip = rec.chip
    m.instance = int(rec.instance) & 0xFF
    m.bus = rec.bus
    m.direction = int(rec.direction)
    m.sequence = int(rec.sequence) & 0xFFFFFFFF
    m.data = bytes(rec.data)
    m.clean_data = bytes(rec.clean_data)
    m.fault_mask = bytes(rec.fault_mask)
    m.fault_ids = list(rec.fault_ids)
    return m


def actuator_command_msg(t_ns: int, controls: Sequence[float], source: int, armed: bool, lockstep: bool,
                         frame_id: str = "") -> ActuatorCommand:
    m = ActuatorCommand()
    m.header.stamp = stamp_from_ns(t_ns)
    m.header.frame_id = frame_id
    m.t_ns = max(int(t_ns), 0)
    m.controls = [float(c) for c in controls]
    m.source = int(source)
    m.armed = bool(armed)
    m.lockstep = bool(lockstep)
    return m
