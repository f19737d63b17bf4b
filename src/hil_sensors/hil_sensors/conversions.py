"""The one place where hil_sensors samples meet ROS messages.

Frames: the models work in the sensor's FRD body axes and NED; messages are REP-103 (FLU body,
ENU world), converted here with ``hil_dynamics.models.frames`` and nowhere else in this package.
Units are SI on every topic (m/s^2, rad/s, tesla, Pa, degC, WGS84 deg and m). Covariances are
diagonal, from the chain's noise model (``ChainConfig.white_variance``); a quantity that the faults
made undeliverable on a sample has NaN values and covariance ``[-1, 0, ...]`` ("not provided",
sensor_msgs convention). ``ImuBatch`` carries the FRD chip-rate samples as the chip's FIFO would.

The conventions are written once, as column (bulk) builders: ``*_columns(sample, ...)`` turn a
model sample batch into the messages of one topic as :class:`Columns` (which samples are published,
their stamps, one array per message field). The nodes build their messages from them
(:func:`fill`, :class:`ImuMessages`) and the offline campaign runner (hil_campaigns.runner)
serialises the same columns in bulk, so both give the same payloads.

Truth comes in as ``hil_msgs/VehicleState``; its conversion to ``TruthBatch`` is owned by
hil_dynamics and re-exported here (``truth_from_msg``, ``truth_to_msg`` of ``hil_dynamics.conversions``).
"""

from __future__ import annotations

import array
import functools
from collections.abc import Iterator
from dataclasses import dataclass, field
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
    "LABEL_QUANTITY",
    "Columns",
    "ImuMessages",
    "SV_FIELDS",
    "Ragged",
    "baro_columns",
    "baro_msgs",
    "by_sample",
    "diag9",
    "fill",
    "gnss_columns",
    "gnss_msgs",
    "imu_batch_columns",
    "imu_columns",
    "imu_message_columns",
    "imu_temperature_columns",
    "label_msg",
    "mag_columns",
    "mag_msgs",
    "stamp_from_ns",
    "truth_from_msg",
    "truth_to_msg",
]

NOT_PROVIDED = np.array([-1.0] + [0.0] * 8)
"""sensor_msgs covariance "not provided" (a quantity the faults made undeliverable)."""

LABEL_QUANTITY = {"imu": "imu", "mag": "mag", "baro": "pressure", "gnss": "position"}
"""The ``quantity`` of each sensor kind's ``hil_msgs/FaultLabel``."""

_GNSS_F32 = ("gdop", "pdop", "hdop", "vdop", "tdop", "h_acc_m", "v_acc_m", "s_acc_mps")
SV_FIELDS = (("sv_prn", np.uint8), ("sv_elevation_deg", np.float32), ("sv_azimuth_deg", np.float32),
       ("sv_cn0_dbhz", np.float32), ("sv_used", np.bool_), ("sv_healthy", np.bool_))


@dataclass(frozen=True)
class Ragged:
    """A variable-length field: message ``i`` holds ``values[starts[i]:starts[i] + counts[i]]`` (flattened)."""

    values: NDArray[Any]
    starts: NDArray[np.int64]
    counts: NDArray[np.int64]

    def row(self, i: int) -> NDArray[Any]:
        s = int(self.starts[i])
        return self.values[s:s + int(self.counts[i])].reshape(-1)

    def block(self, idx: NDArray[np.intp], width: int) -> NDArray[Any]:
        """Messages ``idx`` (all of ``width`` values) as one ``(len(idx), width * ...)`` array; a reshaped
        slice when they are back to back (the usual case), so no index array and no gather."""
        v = self.values.reshape(self.values.shape[0], -1)
        starts = self.starts[idx]
        m = starts.shape[0]
        if m and int(starts[-1]) - int(starts[0]) == (m - 1) * width and np.all(np.diff(starts) == width):
            s0 = int(starts[0])
            return v[s0:s0 + m * width].reshape(m, width * v.shape[1])
        return v[starts[:, None] + np.arange(width)].reshape(m, width * v.shape[1])


@dataclass(frozen=True)
class Columns:
    """The messages of one topic for a sample batch, column-wise: message ``i`` is row ``i`` of each field.

    ``rows``: the sample indices the messages belong to (which samples are published); ``t_ns``:
    their stamps (``header.stamp``; the frame id is the instance); ``fields``: message field path
    (dotted for a nested field; a vector sub-message takes an ``(n, 3)`` array) -> one row per
    message, or a :class:`Ragged`; ``const``: fields with the same value in every message.
    """

    rows: NDArray[np.intp]
    t_ns: NDArray[np.int64]
    fields: dict[str, Any]
    const: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.rows.shape[0])


def diag9(var: Any) -> NDArray[np.float64]:
    """A 3x3 diagonal covariance, row-major, from 3 variances (or one for all axes); read-only."""
    return _diag9(tuple(np.asarray(var, dtype=float).ravel().tolist()))


@functools.lru_cache(maxsize=64)
def _diag9(var: tuple[float, ...]) -> NDArray[np.float64]:
    v = np.zeros(9)
    v[[0, 4, 8]] = np.broadcast_to(np.asarray(var), (3,))
    v.flags.writeable = False
    return v


def _where_rows(mask: NDArray[np.bool_], a: NDArray[Any], b: Any) -> NDArray[Any]:
    """Per row: ``a`` where ``mask`` else ``b`` (``b`` broadcast)."""
    return np.where(mask.reshape(-1, *([1] * (a.ndim - 1))), a, b)


def _nan_where_invalid_f32(x: NDArray[np.float64], valid: NDArray[np.bool_]) -> NDArray[np.float32]:
    """``np.where(valid[:, None], x, nan).astype(float32)`` without the float64 temporary."""
    out = x.astype(np.float32)
    if not valid.all():
        out[~valid] = np.nan
    return out


def _all(n: int) -> NDArray[np.intp]:
    return np.arange(n, dtype=np.intp)


# ---------------------------------------------------------------------------------------- columns
_IMU_CONST = {"orientation.w": 1.0, "orientation_covariance": NOT_PROVIDED}  # of every Imu message here


def imu_columns(sample: ImuSample, accel_var: Any, gyro_var: Any) -> tuple[Columns, Columns]:
    """``(imu, imu_clean)`` (sensor_msgs/Imu, FLU): :func:`imu_message_columns`, and the clean message
    of every sample; orientation not provided."""
    t = sample.t_ns
    c = sample.clean
    clean = Columns(_all(t.shape[0]), t, {
        "linear_acceleration": frd_to_flu(c.accel_frd_mps2), "angular_velocity": frd_to_flu(c.gyro_frd_radps)},
        {**_IMU_CONST, "linear_acceleration_covariance": diag9(accel_var), "angular_velocity_covariance": diag9(gyro_var)})
    return imu_message_columns(sample, accel_var, gyro_var), clean



def imu_message_columns(sample: ImuSample, accel_var: Any, gyro_var: Any) -> Columns:
    """The published sensor_msgs/Imu (FLU) of a batch: the faulted message of every sample on which the
    faults deliver accel or gyro (an undelivered one NaN with covariance "not provided"), what the
    IMU node publishes and a DUT reads; orientation not provided."""
    t = sample.t_ns
    cov_a, cov_g = diag9(accel_var), diag9(gyro_var)
    const = dict(_IMU_CONST)
    a_ok, g_ok = sample.accel_valid, sample.gyro_valid
    f = sample.faulted
    n_all = t.shape[0]
    if a_ok.all() and g_ok.all():  # the usual case: everything delivered (the same values, no masking)
        return Columns(_all(n_all), t, {
            "linear_acceleration": frd_to_flu(f.accel_frd_mps2), "angular_velocity": frd_to_flu(f.gyro_frd_radps),
            "linear_acceleration_covariance": cov_a[None][np.zeros(n_all, np.intp)],
            "angular_velocity_covariance": cov_g[None][np.zeros(n_all, np.intp)]}, const)
    return _imu_faulted(sample, cov_a, cov_g, const)


def _imu_faulted(sample: ImuSample, cov_a: NDArray[np.float64], cov_g: NDArray[np.float64],
                 const: dict[str, Any]) -> Columns:
    t, f = sample.t_ns, sample.faulted
    a_ok, g_ok = sample.accel_valid, sample.gyro_valid
    pub = a_ok | g_ok
    n = int(pub.sum())
    return Columns(np.flatnonzero(pub), t[pub], {
        "linear_acceleration": _where_rows(a_ok, frd_to_flu(f.accel_frd_mps2), np.nan)[pub],
        "angular_velocity": _where_rows(g_ok, frd_to_flu(f.gyro_frd_radps), np.nan)[pub],
        "linear_acceleration_covariance": _where_rows(a_ok[pub], np.broadcast_to(cov_a, (n, 9)), NOT_PROVIDED),
        "angular_velocity_covariance": _where_rows(g_ok[pub], np.broadcast_to(cov_g, (n, 9)), NOT_PROVIDED)},
        const)


def imu_batch_columns(sample: ImuSample, rows: NDArray[np.intp], gyro_dt_ns: int, accel_dt_ns: int) -> Columns:
    """``hil_msgs/ImuBatch`` of samples ``rows`` (the published ones): the faulted FRD chip samples of
    each period as they enter the FIFO (float32, NaN = not delivered), ``t0_ns`` of the first."""
    ch = sample.chip
    go, ao = ch.gyro_offsets, ch.accel_offsets
    ng, na = (go[1:] - go[:-1])[rows], (ao[1:] - ao[:-1])[rows]
    n_chip = len(ch.gyro_t_ns)
    t0 = np.where(ng > 0, ch.gyro_t_ns[np.minimum(go[rows], max(n_chip - 1, 0))] if n_chip else 0,
                  sample.t_ns[rows])
    return Columns(rows, sample.t_ns[rows], {
        "t0_ns": t0.astype(np.uint64), "temp_degc": sample.faulted.temp_degc[rows].astype(np.float32),
        "gyro_frd_radps": Ragged(_nan_where_invalid_f32(ch.gyro_faulted, ch.gyro_valid), go[rows], ng),
        "accel_frd_mps2": Ragged(_nan_where_invalid_f32(ch.accel_faulted, ch.accel_valid), ao[rows], na)},
        {"gyro_dt_ns": int(gyro_dt_ns), "accel_dt_ns": int(accel_dt_ns)})


def imu_temperature_columns(sample: ImuSample, period_ns: int, every: int, variance: float) -> Columns:
    """``sensor_msgs/Temperature`` [degC] of every ``every``-th sample of the grid (``t // period``)
    whose die temperature was delivered."""
    t, temp = sample.t_ns, sample.faulted.temp_degc
    sel = ((t // period_ns) % every == 0) & np.isfinite(temp)
    return Columns(np.flatnonzero(sel), t[sel], {"temperature": temp[sel]}, {"variance": float(variance)})


def mag_columns(sample: MagSample, variance_t2: Any) -> tuple[Columns, Columns]:
    """``(mag, mag_clean)`` (sensor_msgs/MagneticField [T], FLU): faulted where delivered, clean always."""
    cov = {"magnetic_field_covariance": diag9(variance_t2)}
    t, ok = sample.t_ns, sample.valid
    mag = Columns(np.flatnonzero(ok), t[ok], {"magnetic_field": frd_to_flu(sample.faulted[ok])}, cov)
    clean = Columns(_all(t.shape[0]), t, {"magnetic_field": frd_to_flu(sample.clean)}, cov)
    return mag, clean


def baro_columns(sample: BaroSample, variance_pa2: float, temp_variance_degc2: float
                 ) -> tuple[Columns, Columns, Columns]:
    """``(pressure, pressure_clean, temperature)``: sensor_msgs/FluidPressure [Pa] faulted where
    delivered and clean always; sensor_msgs/Temperature [degC], the chip's reading where delivered."""
    t, ok = sample.t_ns, sample.valid
    var = {"variance": float(variance_pa2)}
    p = Columns(np.flatnonzero(ok), t[ok], {"fluid_pressure": sample.pressure_pa_faulted[ok]}, var)
    clean = Columns(_all(t.shape[0]), t, {"fluid_pressure": sample.pressure_pa_clean}, var)
    temp = sample.temp_degc_faulted
    sel = np.isfinite(temp)
    return p, clean, Columns(np.flatnonzero(sel), t[sel], {"temperature": temp[sel]},
                             {"variance": float(temp_variance_degc2)})


def _fix_columns(sol: Any, t: NDArray[np.int64], sel: NDArray[np.bool_]) -> Columns:
    h, v = sol.h_acc_m[sel], sol.v_acc_m[sel]
    known = np.isfinite(h) & np.isfinite(v)
    cov = np.zeros((h.shape[0], 9))
    cov[:, 0] = cov[:, 4] = np.where(known, h * h / 2, 0.0)
    cov[:, 8] = np.where(known, v * v, 0.0)
    return Columns(np.flatnonzero(sel), t[sel], {
        "status.status": np.where(sol.fix_type[sel] == FIX_NONE, NavSatStatus.STATUS_NO_FIX,
                                  NavSatStatus.STATUS_FIX).astype(np.int8),
        "latitude": sol.lat_deg[sel], "longitude": sol.lon_deg[sel], "altitude": sol.alt_m[sel],
        "position_covariance": cov,
        "position_covariance_type": np.where(known, NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN,
                                             NavSatFix.COVARIANCE_TYPE_UNKNOWN).astype(np.uint8)},
        {"status.service": NavSatStatus.SERVICE_GPS | NavSatStatus.SERVICE_GLONASS})


def _sv_ragged(arr: Any, used: Any, dtype: Any) -> Ragged:
    if isinstance(used, np.ndarray) and used.ndim == 2:
        counts = used.sum(axis=1).astype(np.int64)
        values = np.asarray(arr)[used].astype(dtype)
    else:  # one array per solution (satellite lists of varying length)
        counts = np.array([int(np.count_nonzero(u)) for u in used], dtype=np.int64)
        values = np.concatenate([np.asarray(a)[u] for a, u in zip(arr, used, strict=True)] or [np.zeros(0)])
        values = values.astype(dtype)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.int64)
    return Ragged(values, starts, counts)


def gnss_columns(sample: GnssSample) -> tuple[Columns, Columns, Columns, Columns]:
    """``(fix, fix_clean, vel, status)`` of a receiver batch.

    ``fix``/``fix_clean``: sensor_msgs/NavSatFix (WGS84 deg, m; faulted where delivered, clean
    always); ``h_acc_m`` is the horizontal 1-sigma radius, so east and north get ``h_acc^2 / 2``, up
    ``v_acc^2`` (covariance unknown without accuracies). ``vel``: geometry_msgs/TwistWithCovarianceStamped
    (ENU m/s, variance ``s_acc^2 / 3`` per axis, -1 unknown), only with a fix (a receiver without one
    reports none). ``status``: hil_msgs/GnssStatus of every solution, the used satellites and the
    active fault ids.
    """
    t, ok, f, lab = sample.t_ns, sample.valid, sample.faulted, sample.labels
    n = t.shape[0]
    fix = _fix_columns(f, t, ok)
    clean = _fix_columns(sample.clean, t, np.ones_like(ok))
    has_vel = ok & (f.fix_type != FIX_NONE)
    sacc = f.s_acc_mps[has_vel]
    cov = np.zeros((int(has_vel.sum()), 36))
    var = np.where(np.isfinite(sacc), sacc * sacc / 3.0, -1.0)
    cov[:, 0] = cov[:, 7] = cov[:, 14] = var
    vel = Columns(np.flatnonzero(has_vel), t[has_vel], {
        "twist.twist.linear": ned_to_enu(f.vel_ned_mps[has_vel]), "twist.covariance": cov})
    prn = f.sv_prn
    used = np.asarray(prn) != 0 if np.ndim(prn) == 2 else [np.asarray(p) != 0 for p in prn]
    active = np.asarray(lab.active, dtype=bool).reshape(len(lab.fault_ids), n)
    ids = np.asarray(lab.fault_ids, dtype=object)
    fields: dict[str, Any] = {
        "t_ns": t.astype(np.uint64),
        "fix_type": np.where(ok, np.asarray(f.fix_type), FIX_NONE).astype(np.uint8),
        "satellites_used": np.asarray(f.satellites_used).astype(np.uint8),
        "satellites_visible": np.asarray(f.satellites_visible).astype(np.uint8),
        **{name: np.asarray(getattr(f, name)).astype(np.float32) for name in _GNSS_F32},
        "clock_bias_s": np.asarray(f.clock_bias_s, dtype=np.float64),
        **{name: _sv_ragged(getattr(f, name), used, dt) for name, dt in SV_FIELDS},
        "active_faults": [tuple(ids[active[:, k]].tolist()) for k in range(n)]}
    status = Columns(_all(n), t, fields, {"fidelity": sample.fidelity, "receiver_filter": sample.receiver_filter})
    return fix, clean, vel, status


# ---------------------------------------------------------------------------------------- messages
def _set(m: Any, path: str, value: Any) -> None:
    *parents, name = path.split(".")
    for p in parents:
        m = getattr(m, p)
    cur = getattr(m, name)
    if hasattr(cur, "get_fields_and_field_types"):  # a vector sub-message: components in field order
        for sub, v in zip(cur.get_fields_and_field_types(), np.asarray(value).tolist(), strict=True):
            setattr(cur, sub, v)
    elif isinstance(cur, bool):
        setattr(m, name, bool(value))
    elif isinstance(cur, float):
        setattr(m, name, float(value))
    elif isinstance(cur, int):
        setattr(m, name, int(value))
    elif isinstance(cur, str):
        setattr(m, name, str(value))
    elif isinstance(cur, np.ndarray):  # a fixed-size array
        setattr(m, name, np.asarray(value, dtype=cur.dtype))
    elif isinstance(cur, array.array):
        setattr(m, name, array.array(cur.typecode, np.asarray(value).tolist()))
    else:  # a sequence of bool or string
        setattr(m, name, [v.item() if isinstance(v, np.generic) else v for v in value])


def fill(msg: Any, cols: Columns, i: int, frame_id: str) -> Any:
    """``msg`` (a message of the columns' type) as message ``i`` of ``cols``, stamped, in ``frame_id``."""
    msg.header.stamp = stamp_from_ns(int(cols.t_ns[i]))
    msg.header.frame_id = frame_id
    for path, v in cols.const.items():
        _set(msg, path, v)
    for path, v in cols.fields.items():
        _set(msg, path, v.row(i) if isinstance(v, Ragged) else v[i])
    return msg


def by_sample(cols: Columns, n: int) -> list[int | None]:
    """For each of ``n`` samples the index of its message in ``cols`` (None: none published)."""
    out: list[int | None] = [None] * n
    for j, k in enumerate(cols.rows.tolist()):
        out[k] = j
    return out


class ImuMessages:
    """Reusable message objects for the IMU node's 1 kHz stream (:func:`imu_columns`,
    :func:`imu_batch_columns`, :func:`label_msg`, built without per-message allocation).

    ``messages(sample)`` yields per sample ``(imu or None, imu_clean, batch or None, label)``;
    the objects are reused, so publish each before taking the next.
    """

    def __init__(self, frame_id: str, accel_var: NDArray[np.float64], gyro_var: NDArray[np.float64],
                 gyro_dt_ns: int, accel_dt_ns: int, target: str) -> None:
        self.frame_id = frame_id
        self.accel_var, self.gyro_var = accel_var, gyro_var
        self.gyro_dt_ns, self.accel_dt_ns = int(gyro_dt_ns), int(accel_dt_ns)
        self.imu, self.clean, self.batch, self.label = Imu(), Imu(), ImuBatch(), FaultLabel()
        for m in (self.imu, self.clean, self.batch, self.label):
            m.header.frame_id = frame_id
        self.label.target = target
        self.label.quantity = LABEL_QUANTITY["imu"]
        self._const_done = False

    @staticmethod
    def _stamp(m: Any, t_ns: int) -> None:
        t = max(int(t_ns), 0)
        m.header.stamp.sec = t // 1_000_000_000
        m.header.stamp.nanosec = t % 1_000_000_000

    def messages(self, sample: ImuSample) -> Iterator[tuple[Imu | None, Imu, ImuBatch | None, FaultLabel]]:
        imu_c, clean_c = imu_columns(sample, self.accel_var, self.gyro_var)
        batch_c = imu_batch_columns(sample, imu_c.rows, self.gyro_dt_ns, self.accel_dt_ns)
        if not self._const_done:
            for m, cols in ((self.imu, imu_c), (self.clean, clean_c), (self.batch, batch_c)):
                for path, v in cols.const.items():
                    _set(m, path, v)
            self._const_done = True
        acc_c = clean_c.fields["linear_acceleration"].tolist()
        gyr_c = clean_c.fields["angular_velocity"].tolist()
        acc_f = imu_c.fields["linear_acceleration"].tolist()
        gyr_f = imu_c.fields["angular_velocity"].tolist()
        cov_a, cov_g = imu_c.fields["linear_acceleration_covariance"], imu_c.fields["angular_velocity_covariance"]
        t0, temp = batch_c.fields["t0_ns"].tolist(), batch_c.fields["temp_degc"].tolist()
        g_chip, a_chip = batch_c.fields["gyro_frd_radps"], batch_c.fields["accel_frd_mps2"]
        pub = by_sample(imu_c, len(sample))
        t_list = sample.t_ns.tolist()
        for k, t_ns in enumerate(t_list):
            cl = self.clean
            self._stamp(cl, t_ns)
            la, av = cl.linear_acceleration, cl.angular_velocity
            la.x, la.y, la.z = acc_c[k]
            av.x, av.y, av.z = gyr_c[k]
            imu = batch = None
            j = pub[k]
            if j is not None:
                imu = self.imu
                self._stamp(imu, t_ns)
                la, av = imu.linear_acceleration, imu.angular_velocity
                la.x, la.y, la.z = acc_f[j]
                av.x, av.y, av.z = gyr_f[j]
                imu.linear_acceleration_covariance = cov_a[j]
                imu.angular_velocity_covariance = cov_g[j]
                batch = self.batch
                self._stamp(batch, t_ns)
                batch.t0_ns = int(t0[j])
                batch.gyro_frd_radps = g_chip.row(j)
                batch.accel_frd_mps2 = a_chip.row(j)
                batch.temp_degc = temp[j]
            lab = self.label
            self._stamp(lab, t_ns)
            lab.t_ns = int(t_ns)
            ids, modes = sample.labels.at(k) if sample.labels.fault_ids else ([], [])
            lab.fault_ids = ids
            lab.modes = modes
            yield imu, cl, batch, lab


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


def mag_msgs(sample: MagSample, frame_id: str, variance_t2: Any
             ) -> list[tuple[MagneticField | None, MagneticField]]:
    """Per sample ``(faulted or None, clean)`` sensor_msgs/MagneticField (:func:`mag_columns`)."""
    mag, clean = mag_columns(sample, variance_t2)
    idx = by_sample(mag, len(sample))
    return [(None if j is None else fill(MagneticField(), mag, j, frame_id), fill(MagneticField(), clean, k, frame_id))
            for k, j in enumerate(idx)]


def baro_msgs(sample: BaroSample, frame_id: str, variance_pa2: float, temp_variance: float
              ) -> list[tuple[FluidPressure | None, FluidPressure, Temperature | None]]:
    """Per sample ``(faulted pressure or None, clean pressure, temperature or None)`` (:func:`baro_columns`)."""
    p, clean, temp = baro_columns(sample, variance_pa2, temp_variance)
    ip, it = by_sample(p, len(sample)), by_sample(temp, len(sample))
    return [(None if ip[k] is None else fill(FluidPressure(), p, ip[k], frame_id),
             fill(FluidPressure(), clean, k, frame_id),
             None if it[k] is None else fill(Temperature(), temp, it[k], frame_id)) for k in range(len(sample))]


def gnss_msgs(sample: GnssSample, frame_id: str
              ) -> list[tuple[NavSatFix | None, NavSatFix, TwistWithCovarianceStamped | None, GnssStatus]]:
    """Per solution ``(faulted fix or None, clean fix, ENU velocity or None, status)`` (:func:`gnss_columns`)."""
    fix, clean, vel, status = gnss_columns(sample)
    n = len(sample)
    i_fix, i_vel = by_sample(fix, n), by_sample(vel, n)
    return [(None if i_fix[k] is None else fill(NavSatFix(), fix, i_fix[k], frame_id),
             fill(NavSatFix(), clean, k, frame_id),
             None if i_vel[k] is None else fill(TwistWithCovarianceStamped(), vel, i_vel[k], frame_id),
             fill(GnssStatus(), status, k, frame_id)) for k in range(n)]
