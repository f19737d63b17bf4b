"""The one place where hil_sensors samples meet ROS messages.

Frames: the models work in the sensor's FRD body axes and NED; messages are REP-103 (FLU body,
ENU world), converted here with ``hil_dynamics.models.frames`` and nowhere else in this package.
Units are SI on every topic (m/s^2, rad/s, tesla, Pa, degC, WGS84 deg and m). Covariances are
diagonal, from the chain's noise model (``ChainConfig.white_variance``); a quantity that the faults
made undeliverable on a sample has NaN values and covariance ``[-1, 0, ...]`` ("not provided",
sensor_msgs convention). ``ImuBatch`` carries the FRD chip-rate samples as the chip's FIFO would.

Truth comes in as ``hil_msgs/VehicleState``; its conversion to ``TruthBatch`` is owned by
hil_dynamics and re-exported here (``truth_from_msg``, ``truth_to_msg`` of ``hil_dynamics.conversions``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from geometry_msgs.msg import TwistWithCovarianceStamped
from numpy.typing import NDArray
from sensor_msgs.msg import FluidPressure, Imu, MagneticField, NavSatFix, NavSatStatus, Temperature

from hil_common.stamps import stamp_from_ns
from hil_dynamics.conversions import truth_from_msg, truth_to_msg
from hil_dynamics.models.frames import frd_to_flu, ned_to_enu
from hil_msgs.msg import FaultLabel, GnssStatus, ImuBatch
from hil_sensors.models.baro import BaroSample
from hil_sensors.models.chain import Labels
from hil_sensors.models.gnss import FIX_NONE, GnssSample
from hil_sensors.models.imu import ImuSample
from hil_sensors.models.mag import MagSample

__all__ = [
    "ImuMessages",
    "baro_msgs",
    "gnss_msgs",
    "imu_batch_msg",
    "imu_msg",
    "label_msg",
    "mag_msg",
    "stamp_from_ns",
    "temperature_msg",
    "truth_from_msg",
    "truth_to_msg",
]




def _diag9(var: NDArray[np.float64] | None) -> list[float]:
    if var is None:
        return [-1.0] + [0.0] * 8
    return [float(var[0]), 0.0, 0.0, 0.0, float(var[1]), 0.0, 0.0, 0.0, float(var[2])]


def _vec(target: Any, v: NDArray[np.float64]) -> None:
    target.x, target.y, target.z = float(v[0]), float(v[1]), float(v[2])


def imu_msg(sample: ImuSample, k: int, frame_id: str, accel_var: NDArray[np.float64],
            gyro_var: NDArray[np.float64], clean: bool = False) -> Imu | None:
    """``sensor_msgs/Imu`` (FLU) of publish sample ``k``; None if the faults deliver nothing."""
    vals = sample.clean if clean else sample.faulted
    a_ok = True if clean else bool(sample.accel_valid[k])
    g_ok = True if clean else bool(sample.gyro_valid[k])
    if not (a_ok or g_ok):
        return None
    m = Imu()
    m.header.stamp = stamp_from_ns(int(sample.t_ns[k]))
    m.header.frame_id = frame_id
    m.orientation.w = 1.0
    m.orientation_covariance = [-1.0] + [0.0] * 8
    _vec(m.linear_acceleration, frd_to_flu(vals.accel_frd_mps2[k]) if a_ok else np.full(3, math.nan))
    _vec(m.angular_velocity, frd_to_flu(vals.gyro_frd_radps[k]) if g_ok else np.full(3, math.nan))
    m.linear_acceleration_covariance = _diag9(accel_var if a_ok else None)
    m.angular_velocity_covariance = _diag9(gyro_var if g_ok else None)
    return m


class ImuMessages:
    """Reusable message objects for the IMU node's 1 kHz stream (the same content as :func:`imu_msg`,
    :func:`imu_batch_msg`, :func:`label_msg`, built without per-message allocation).

    ``messages(sample)`` yields per publish sample ``(imu or None, imu_clean, batch or None, label)``;
    the objects are reused, so publish each before taking the next.
    """

    def __init__(self, frame_id: str, accel_var: NDArray[np.float64], gyro_var: NDArray[np.float64],
                 gyro_dt_ns: int, accel_dt_ns: int, target: str) -> None:
        self.frame_id = frame_id
        self._cov_a = _diag9(accel_var)
        self._cov_g = _diag9(gyro_var)
        self._cov_none = _diag9(None)
        self.imu, self.clean, self.batch, self.label = Imu(), Imu(), ImuBatch(), FaultLabel()
        for m in (self.imu, self.clean, self.batch, self.label):
            m.header.frame_id = frame_id
        for m in (self.imu, self.clean):
            m.orientation.w = 1.0
            m.orientation_covariance = self._cov_none
        self.clean.linear_acceleration_covariance = self._cov_a
        self.clean.angular_velocity_covariance = self._cov_g
        self.batch.gyro_dt_ns = int(gyro_dt_ns)
        self.batch.accel_dt_ns = int(accel_dt_ns)
        self.label.target = target
        self.label.quantity = "imu"

    @staticmethod
    def _stamp(m: Any, t_ns: int) -> None:
        t = max(int(t_ns), 0)
        m.header.stamp.sec = t // 1_000_000_000
        m.header.stamp.nanosec = t % 1_000_000_000

    def messages(self, sample: ImuSample) -> Any:
        n = len(sample)
        acc_c = frd_to_flu(sample.clean.accel_frd_mps2).tolist()
        gyr_c = frd_to_flu(sample.clean.gyro_frd_radps).tolist()
        acc_f = frd_to_flu(sample.faulted.accel_frd_mps2).tolist()
        gyr_f = frd_to_flu(sample.faulted.gyro_frd_radps).tolist()
        a_ok = sample.accel_valid.tolist()
        g_ok = sample.gyro_valid.tolist()
        t_list = sample.t_ns.tolist()
        temps = sample.faulted.temp_degc.tolist()
        c = sample.chip
        g_off, a_off = c.gyro_offsets.tolist(), c.accel_offsets.tolist()
        g_chip = np.where(c.gyro_valid[:, None], c.gyro_faulted, np.nan).astype(np.float32)
        a_chip = np.where(c.accel_valid[:, None], c.accel_faulted, np.nan).astype(np.float32)
        g_t = c.gyro_t_ns.tolist()
        for k in range(n):
            t_ns = t_list[k]
            cl = self.clean
            self._stamp(cl, t_ns)
            la, av = cl.linear_acceleration, cl.angular_velocity
            la.x, la.y, la.z = acc_c[k]
            av.x, av.y, av.z = gyr_c[k]
            imu = None
            batch = None
            if a_ok[k] or g_ok[k]:
                imu = self.imu
                self._stamp(imu, t_ns)
                la, av = imu.linear_acceleration, imu.angular_velocity
                la.x, la.y, la.z = acc_f[k] if a_ok[k] else (math.nan, math.nan, math.nan)
                av.x, av.y, av.z = gyr_f[k] if g_ok[k] else (math.nan, math.nan, math.nan)
                imu.linear_acceleration_covariance = self._cov_a if a_ok[k] else self._cov_none
                imu.angular_velocity_covariance = self._cov_g if g_ok[k] else self._cov_none
                batch = self.batch
                self._stamp(batch, t_ns)
                g0, g1, a0, a1 = g_off[k], g_off[k + 1], a_off[k], a_off[k + 1]
                batch.t0_ns = int(g_t[g0]) if g1 > g0 else int(t_ns)
                batch.gyro_frd_radps = g_chip[g0:g1].ravel()
                batch.accel_frd_mps2 = a_chip[a0:a1].ravel()
                batch.temp_degc = temps[k] if math.isfinite(temps[k]) else math.nan
            lab = self.label
            self._stamp(lab, t_ns)
            lab.t_ns = int(t_ns)
            ids, modes = sample.labels.at(k) if sample.labels.fault_ids else ([], [])
            lab.fault_ids = ids
            lab.modes = modes
            yield imu, cl, batch, lab


def temperature_msg(t_ns: int, temp_degc: float, frame_id: str, variance: float) -> Temperature | None:
    """``sensor_msgs/Temperature`` [degC]; None for a NaN (undelivered) reading."""
    if not math.isfinite(temp_degc):
        return None
    m = Temperature()
    m.header.stamp = stamp_from_ns(t_ns)
    m.header.frame_id = frame_id
    m.temperature = float(temp_degc)
    m.variance = float(variance)
    return m


def imu_batch_msg(sample: ImuSample, k: int, frame_id: str, gyro_dt_ns: int, accel_dt_ns: int) -> ImuBatch:
    """``hil_msgs/ImuBatch`` of publish sample ``k``: the faulted FRD chip samples (NaN = not delivered)."""
    g, a, t0 = sample.chip_samples(k)
    m = ImuBatch()
    m.header.stamp = stamp_from_ns(int(sample.t_ns[k]))
    m.header.frame_id = frame_id
    m.t0_ns = int(t0)
    m.gyro_dt_ns = int(gyro_dt_ns)
    m.accel_dt_ns = int(accel_dt_ns)
    m.gyro_frd_radps = g.astype(np.float32).ravel().tolist()
    m.accel_frd_mps2 = a.astype(np.float32).ravel().tolist()
    temp = float(sample.faulted.temp_degc[k])
    m.temp_degc = temp if math.isfinite(temp) else float("nan")
    return m


def label_msg(labels: Labels, k: int, t_ns: int, target: str, quantity: str, frame_id: str) -> FaultLabel:
    """``hil_msgs/FaultLabel`` of sample ``k`` (the faults acting on it, empty = healthy)."""
    ids, modes = labels.at(k)
    m = FaultLabel()
    m.header.stamp = stamp_from_ns(t_ns)
    m.header.frame_id = frame_id
    m.t_ns = int(t_ns)
    m.target = target
    m.quantity = quantity
    m.fault_ids = ids
    m.modes = modes
    return m


def mag_msg(sample: MagSample, k: int, frame_id: str, variance_t2: NDArray[np.float64],
            clean: bool = False) -> MagneticField | None:
    """``sensor_msgs/MagneticField`` [T], FLU; None if the faults deliver nothing."""
    if not clean and not bool(sample.valid[k]):
        return None
    v = (sample.clean if clean else sample.faulted)[k]
    m = MagneticField()
    m.header.stamp = stamp_from_ns(int(sample.t_ns[k]))
    m.header.frame_id = frame_id
    _vec(m.magnetic_field, frd_to_flu(v))
    m.magnetic_field_covariance = _diag9(variance_t2)
    return m


def baro_msgs(sample: BaroSample, k: int, frame_id: str, variance_pa2: float, temp_variance: float
              ) -> tuple[FluidPressure | None, FluidPressure, Temperature | None]:
    """(faulted pressure or None, clean pressure, temperature reading or None) of sample ``k``."""
    t_ns = int(sample.t_ns[k])

    def fp(p: float) -> FluidPressure:
        m = FluidPressure()
        m.header.stamp = stamp_from_ns(t_ns)
        m.header.frame_id = frame_id
        m.fluid_pressure = float(p)
        m.variance = float(variance_pa2)
        return m

    faulted = fp(sample.pressure_pa_faulted[k]) if bool(sample.valid[k]) else None
    temp = temperature_msg(t_ns, float(sample.temp_degc_faulted[k]), frame_id, temp_variance)
    return faulted, fp(sample.pressure_pa_clean[k]), temp


def _navsat(sol: Any, k: int, t_ns: int, frame_id: str) -> NavSatFix:
    m = NavSatFix()
    m.header.stamp = stamp_from_ns(t_ns)
    m.header.frame_id = frame_id
    m.status.service = NavSatStatus.SERVICE_GPS | NavSatStatus.SERVICE_GLONASS
    fix = int(sol.fix_type[k])
    m.status.status = NavSatStatus.STATUS_NO_FIX if fix == FIX_NONE else NavSatStatus.STATUS_FIX
    m.latitude = float(sol.lat_deg[k])
    m.longitude = float(sol.lon_deg[k])
    m.altitude = float(sol.alt_m[k])
    h, v = float(sol.h_acc_m[k]), float(sol.v_acc_m[k])
    if math.isfinite(h) and math.isfinite(v):
        m.position_covariance = [h * h / 2, 0.0, 0.0, 0.0, h * h / 2, 0.0, 0.0, 0.0, v * v]
        m.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
    else:
        m.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
    return m


def gnss_msgs(sample: GnssSample, k: int, frame_id: str
              ) -> tuple[NavSatFix | None, NavSatFix, TwistWithCovarianceStamped | None, GnssStatus]:
    """(faulted fix or None, clean fix, ENU velocity or None, status) of solution ``k``.

    The velocity is published only with a fix (a receiver without one reports none).
    ``h_acc_m`` is the horizontal 1-sigma radius: each of east and north gets ``h_acc^2 / 2``.
    """
    t_ns = int(sample.t_ns[k])
    ok = bool(sample.valid[k])
    f = sample.faulted
    fix = _navsat(f, k, t_ns, frame_id) if ok else None
    clean = _navsat(sample.clean, k, t_ns, frame_id)
    vel = None
    if ok and int(f.fix_type[k]) != FIX_NONE:
        vel = TwistWithCovarianceStamped()
        vel.header.stamp = stamp_from_ns(t_ns)
        vel.header.frame_id = frame_id
        _vec(vel.twist.twist.linear, ned_to_enu(f.vel_ned_mps[k]))
        s = float(f.s_acc_mps[k])
        cov = [0.0] * 36
        var = s * s / 3.0 if math.isfinite(s) else -1.0
        cov[0] = cov[7] = cov[14] = var
        vel.twist.covariance = cov
    st = GnssStatus()
    st.header.stamp = stamp_from_ns(t_ns)
    st.header.frame_id = frame_id
    st.t_ns = t_ns
    st.fidelity = sample.fidelity
    st.receiver_filter = sample.receiver_filter
    st.fix_type = int(f.fix_type[k]) if ok else FIX_NONE
    st.satellites_used = int(f.satellites_used[k])
    st.satellites_visible = int(f.satellites_visible[k])
    for name in ("gdop", "pdop", "hdop", "vdop", "tdop", "h_acc_m", "v_acc_m", "s_acc_mps"):
        setattr(st, name, float(getattr(f, name)[k]))
    st.clock_bias_s = float(f.clock_bias_s[k])
    used = f.sv_prn[k] != 0
    st.sv_prn = f.sv_prn[k][used].astype(np.uint8).tolist()
    st.sv_elevation_deg = f.sv_elevation_deg[k][used].astype(np.float32).tolist()
    st.sv_azimuth_deg = f.sv_azimuth_deg[k][used].astype(np.float32).tolist()
    st.sv_cn0_dbhz = f.sv_cn0_dbhz[k][used].astype(np.float32).tolist()
    st.sv_used = [bool(x) for x in f.sv_used[k][used]]
    st.sv_healthy = [bool(x) for x in f.sv_healthy[k][used]]
    st.active_faults = sample.labels.at(k)[0]
    return fix, clean, vel, st
