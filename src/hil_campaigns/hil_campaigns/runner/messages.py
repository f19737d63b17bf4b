"""Bulk CDR message layouts: a segment of truth or of one sensor's samples -> its topics' messages in the bag.

The offline run writes what the nodes publish (truth as hil_dynamics' dynamics_node, each sensor as
its hil_sensors node), message for message, as blocks of fixed-layout CDR payloads
(:class:`hil_campaigns.bag.CdrLayout`); the messages whose layout varies (ImuBatch sample counts,
GnssStatus satellite lists) go in groups of equal layout.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_campaigns.bag import BagWriter, CdrLayout, blank, layout_of, stamp_fields
from hil_campaigns.labels import write_labels
from hil_dynamics.models.frames import frd_to_flu, ned_to_enu
from hil_dynamics.models.state import TRUTH_FIELDS, TruthBatch

__all__ = ["SENSOR_TOPICS", "SensorTopics", "layout", "truth_values"]

# the topics of each sensor kind under /hil/<instance>/ (docs/contracts.md), as the nodes publish them
SENSOR_TOPICS: dict[str, dict[str, str]] = {
    "imu": {"imu": "sensor_msgs/msg/Imu", "imu_clean": "sensor_msgs/msg/Imu", "batch": "hil_msgs/msg/ImuBatch",
            "temperature": "sensor_msgs/msg/Temperature", "label": "hil_msgs/msg/FaultLabel"},
    "mag": {"mag": "sensor_msgs/msg/MagneticField", "mag_clean": "sensor_msgs/msg/MagneticField",
            "label": "hil_msgs/msg/FaultLabel"},
    "baro": {"pressure": "sensor_msgs/msg/FluidPressure", "pressure_clean": "sensor_msgs/msg/FluidPressure",
             "temperature": "sensor_msgs/msg/Temperature", "label": "hil_msgs/msg/FaultLabel"},
    "gnss": {"fix": "sensor_msgs/msg/NavSatFix", "fix_clean": "sensor_msgs/msg/NavSatFix",
             "vel": "geometry_msgs/msg/TwistWithCovarianceStamped", "status": "hil_msgs/msg/GnssStatus",
             "label": "hil_msgs/msg/FaultLabel"},
}


def layout(msgtype: str, frame_id: str, store: Any, **values: Any) -> CdrLayout:
    """The CdrLayout of ``msgtype`` with ``header.frame_id`` and the fixed-size ``values`` given."""
    return layout_of(msgtype, blank(msgtype, store, header=blank("std_msgs/msg/Header", store, frame_id=frame_id),
                                    **values), store)


def truth_values(truth: TruthBatch, i0: int, i1: int) -> dict[str, Any]:
    """The ``hil_msgs/VehicleState`` field columns of truth rows ``i0:i1``."""
    t = truth.t_ns[i0:i1]
    vals: dict[str, Any] = {**stamp_fields(t)}
    for name in TRUTH_FIELDS:
        col = getattr(truth, name)[i0:i1]
        vals[name] = col.astype(np.uint64) if name == "t_ns" else col
    return vals


def _diag9(var: Any) -> NDArray[np.float64]:
    v = np.zeros(9)
    v[[0, 4, 8]] = np.broadcast_to(np.asarray(var, dtype=float), (3,))
    return v


_NOT_PROVIDED = np.array([-1.0] + [0.0] * 8)  # sensor_msgs covariance "not provided"
# the label "quantity" each sensor node writes (hil_sensors.nodes.*)
_LABEL_QUANTITY = {"imu": "imu", "mag": "mag", "baro": "pressure", "gnss": "position"}


def _rows(mask: NDArray[np.bool_], a: NDArray[Any], b: NDArray[Any]) -> NDArray[Any]:
    """Per row: ``a`` where ``mask`` else ``b`` (``b`` broadcast)."""
    return np.where(mask.reshape(-1, *([1] * (a.ndim - 1))), a, b)


def _nan_where_invalid_f32(x: NDArray[np.float64], valid: NDArray[np.bool_]) -> NDArray[np.float32]:
    """``np.where(valid[:, None], x, nan).astype(float32)`` without the float64 temporary."""
    out = x.astype(np.float32)
    if not valid.all():
        out[~valid] = np.nan
    return out


def _chip_rows(chip: NDArray[Any], starts: NDArray[np.int64], width: int) -> NDArray[Any]:
    """``chip[starts[:, None] + arange(width)].reshape(len(starts), -1)``; a reshaped slice when the
    segments are back to back (the usual case), so no index array and no gather."""
    m = starts.shape[0]
    if m and int(starts[-1]) - int(starts[0]) == (m - 1) * width and np.all(np.diff(starts) == width):
        s0 = int(starts[0])
        return chip[s0:s0 + m * width].reshape(m, width * chip.shape[1])
    idx = starts[:, None] + np.arange(width)
    return chip[idx].reshape(m, width * chip.shape[1])


class SensorTopics:
    """One sensor instance's topics in a bag: ``write(sample, t)`` writes a segment's messages of every
    topic of the instance, as its hil_sensors node publishes them.

    Mirrors ``hil_sensors.nodes`` + ``hil_sensors.conversions`` message for message (which samples
    are published, NaN and covariance ``[-1, 0, ...]`` for undelivered quantities, frames, variances,
    the IMU temperature decimation), in bulk.
    """

    def __init__(self, name: str, kind: str, model: Any, bag: BagWriter, temperature_decimation: int = 10) -> None:
        self.name, self.kind, self.model, self.bag = name, kind, model, bag
        self.temp_every = int(temperature_decimation)
        self.base = f"/hil/{name}"
        s = bag.store
        if self.kind == "imu":
            self.imu = layout("sensor_msgs/msg/Imu", name, s)
            self.temp = layout("sensor_msgs/msg/Temperature", name, s)
            t = self.model.cfg.temperature
            self.temp_var = t.noise_degc ** 2 + t.lsb_degc ** 2 / 12.0
        elif self.kind == "mag":
            self.mag = layout("sensor_msgs/msg/MagneticField", name, s)
        elif self.kind == "baro":
            self.press = layout("sensor_msgs/msg/FluidPressure", name, s)
            self.temp = layout("sensor_msgs/msg/Temperature", name, s)
        else:
            self.fix = layout("sensor_msgs/msg/NavSatFix", name, s)
            self.vel = layout("geometry_msgs/msg/TwistWithCovarianceStamped", name, s)
        for sfx, msgtype in SENSOR_TOPICS[kind].items():
            bag.add_topic(f"{self.base}/{sfx}", msgtype)

    def write(self, sample: Any, t: NDArray[np.int64]) -> None:
        """The messages of samples ``t`` on every topic of the instance, labels included."""
        getattr(self, f"_write_{self.kind}")(sample, t)
        lab = sample.labels
        write_labels(self.bag, f"{self.base}/label", t, lab.fault_ids, lab.modes, lab.active, target=self.name,
                     quantity=_LABEL_QUANTITY[self.kind], frame_id=self.name)

    def _write_imu(self, sample: Any, t: NDArray[np.int64]) -> None:
        bag, m, b = self.bag, self.model, self.base
        cov_a, cov_g = _diag9(m.accel_variance), _diag9(m.gyro_variance)
        const = {"orientation.w": 1.0, "orientation_covariance": _NOT_PROVIDED}
        a_ok, g_ok = sample.accel_valid, sample.gyro_valid
        pub = a_ok | g_ok
        f = sample.faulted
        bag.write_fields(f"{b}/imu", t[pub], self.imu, {
            **stamp_fields(t[pub]), **const,
            "linear_acceleration": _rows(a_ok, frd_to_flu(f.accel_frd_mps2), np.nan)[pub],
            "angular_velocity": _rows(g_ok, frd_to_flu(f.gyro_frd_radps), np.nan)[pub],
            "linear_acceleration_covariance": _rows(a_ok[pub], np.broadcast_to(cov_a, (int(pub.sum()), 9)),
                                                    _NOT_PROVIDED),
            "angular_velocity_covariance": _rows(g_ok[pub], np.broadcast_to(cov_g, (int(pub.sum()), 9)),
                                                 _NOT_PROVIDED)})
        self._write_batch(sample, np.flatnonzero(pub))
        c = sample.clean
        bag.write_fields(f"{b}/imu_clean", t, self.imu, {
            **stamp_fields(t), **const, "linear_acceleration": frd_to_flu(c.accel_frd_mps2),
            "angular_velocity": frd_to_flu(c.gyro_frd_radps), "linear_acceleration_covariance": cov_a,
            "angular_velocity_covariance": cov_g})
        temp = f.temp_degc
        sel = ((t // m.period_ns) % self.temp_every == 0) & np.isfinite(temp)
        bag.write_fields(f"{b}/temperature", t[sel], self.temp, {**stamp_fields(t[sel]), "temperature": temp[sel],
                                                                 "variance": self.temp_var})

    def _write_batch(self, sample: Any, ks: NDArray[np.intp]) -> None:
        """hil_msgs/ImuBatch of the published samples: faulted FRD chip samples, NaN = not delivered."""
        if ks.size == 0:
            return
        m, ch = self.model, sample.chip
        go, ao = ch.gyro_offsets, ch.accel_offsets
        ng, na = (go[1:] - go[:-1])[ks], (ao[1:] - ao[:-1])[ks]
        g_all = _nan_where_invalid_f32(ch.gyro_faulted, ch.gyro_valid)
        a_all = _nan_where_invalid_f32(ch.accel_faulted, ch.accel_valid)
        t0 = np.where(ng > 0, ch.gyro_t_ns[np.minimum(go[ks], max(len(ch.gyro_t_ns) - 1, 0))] if len(ch.gyro_t_ns)
                      else 0, sample.t_ns[ks])
        temp = sample.faulted.temp_degc[ks]
        topic, s = f"{self.base}/batch", self.bag.store
        for n_g, n_a in sorted(set(zip(ng.tolist(), na.tolist(), strict=True))):
            sel = (ng == n_g) & (na == n_a)
            kk = ks[sel]
            layout = layout_of("hil_msgs/msg/ImuBatch", blank(
                "hil_msgs/msg/ImuBatch", s, header=blank("std_msgs/msg/Header", s, frame_id=self.name),
                gyro_frd_radps=np.zeros(3 * n_g, np.float32), accel_frd_mps2=np.zeros(3 * n_a, np.float32)), s)
            vals: dict[str, Any] = {**stamp_fields(sample.t_ns[kk]), "t0_ns": t0[sel].astype(np.uint64),
                                    "gyro_dt_ns": m.gyro_dt_ns, "accel_dt_ns": m.accel_dt_ns,
                                    "temp_degc": temp[sel].astype(np.float32)}
            if n_g:
                vals["gyro_frd_radps"] = _chip_rows(g_all, go[kk], n_g)
            if n_a:
                vals["accel_frd_mps2"] = _chip_rows(a_all, ao[kk], n_a)
            self.bag.write_fields(topic, sample.t_ns[kk], layout, vals)

    def _write_mag(self, sample: Any, t: NDArray[np.int64]) -> None:
        cov = _diag9(self.model.variance_t2)
        ok = sample.valid
        for sfx, vals, sel in (("mag", sample.faulted, ok), ("mag_clean", sample.clean, np.ones_like(ok))):
            self.bag.write_fields(f"{self.base}/{sfx}", t[sel], self.mag, {
                **stamp_fields(t[sel]), "magnetic_field": frd_to_flu(vals[sel]), "magnetic_field_covariance": cov})

    def _write_baro(self, sample: Any, t: NDArray[np.int64]) -> None:
        m, ok = self.model, sample.valid
        var = m.variance_pa2
        for sfx, vals, sel in (("pressure", sample.pressure_pa_faulted, ok),
                               ("pressure_clean", sample.pressure_pa_clean, np.ones_like(ok))):
            self.bag.write_fields(f"{self.base}/{sfx}", t[sel], self.press,
                                  {**stamp_fields(t[sel]), "fluid_pressure": vals[sel], "variance": var})
        temp = sample.temp_degc_faulted
        sel = np.isfinite(temp)
        self.bag.write_fields(f"{self.base}/temperature", t[sel], self.temp,
                              {**stamp_fields(t[sel]), "temperature": temp[sel], "variance": m.temp_variance_degc2})

    def _write_gnss(self, sample: Any, t: NDArray[np.int64]) -> None:
        bag, b = self.bag, self.base
        ok = sample.valid
        for sfx, sol, sel in (("fix", sample.faulted, ok), ("fix_clean", sample.clean, np.ones_like(ok))):
            tt = t[sel]
            h, v = sol.h_acc_m[sel], sol.v_acc_m[sel]
            known = np.isfinite(h) & np.isfinite(v)
            cov = np.zeros((tt.size, 9))
            cov[:, 0] = cov[:, 4] = np.where(known, h * h / 2, 0.0)
            cov[:, 8] = np.where(known, v * v, 0.0)
            bag.write_fields(f"{b}/{sfx}", tt, self.fix, {
                **stamp_fields(tt), "status.service": 1 | 2,
                "status.status": np.where(sol.fix_type[sel] == 0, -1, 0).astype(np.int8),
                "latitude": sol.lat_deg[sel], "longitude": sol.lon_deg[sel], "altitude": sol.alt_m[sel],
                "position_covariance": cov, "position_covariance_type": np.where(known, 2, 0).astype(np.uint8)})
        f = sample.faulted
        has_vel = ok & (f.fix_type != 0)  # the node publishes a velocity only with a fix
        sacc = f.s_acc_mps[has_vel]
        cov = np.zeros((int(has_vel.sum()), 36))
        var = np.where(np.isfinite(sacc), sacc * sacc / 3.0, -1.0)
        cov[:, 0] = cov[:, 7] = cov[:, 14] = var
        bag.write_fields(f"{b}/vel", t[has_vel], self.vel, {
            **stamp_fields(t[has_vel]), "twist.twist.linear": ned_to_enu(f.vel_ned_mps[has_vel]),
            "twist.covariance": cov})
        self._write_gnss_status(sample, t)

    def _write_gnss_status(self, sample: Any, t: NDArray[np.int64]) -> None:
        """hil_msgs/GnssStatus: per-satellite sequences and the active fault ids vary, so the messages
        go in groups of equal (satellites used, active faults), each group one fixed layout."""
        bag, s, f, lab, ok = self.bag, self.bag.store, sample.faulted, sample.labels, sample.valid
        n = t.shape[0]
        if n == 0:
            return
        prn = np.asarray(f.sv_prn)
        used = prn != 0
        n_used = used.sum(axis=1) if prn.ndim == 2 else np.array([int(np.count_nonzero(p != 0)) for p in prn])
        active = np.asarray(lab.active, dtype=bool).reshape(len(lab.fault_ids), n)
        groups: dict[tuple[int, tuple[str, ...]], list[int]] = {}
        for k in range(n):
            key = (int(n_used[k]), tuple(fid for fid, a in zip(lab.fault_ids, active[:, k], strict=True) if a))
            groups.setdefault(key, []).append(k)
        f32 = ("gdop", "pdop", "hdop", "vdop", "tdop", "h_acc_m", "v_acc_m", "s_acc_mps")
        for (m, faults), ks in groups.items():
            kk = np.asarray(ks, dtype=np.intp)
            layout = layout_of("hil_msgs/msg/GnssStatus", blank(
                "hil_msgs/msg/GnssStatus", s, header=blank("std_msgs/msg/Header", s, frame_id=self.name),
                fidelity=sample.fidelity, receiver_filter=sample.receiver_filter,
                sv_prn=np.zeros(m, np.uint8), sv_elevation_deg=np.zeros(m, np.float32),
                sv_azimuth_deg=np.zeros(m, np.float32), sv_cn0_dbhz=np.zeros(m, np.float32),
                sv_used=np.zeros(m, bool), sv_healthy=np.zeros(m, bool), active_faults=list(faults)), s)
            tk = t[kk]
            vals: dict[str, Any] = {
                **stamp_fields(tk), "t_ns": tk.astype(np.uint64),
                "fix_type": np.where(ok[kk], np.asarray(f.fix_type)[kk], 0).astype(np.uint8),
                "satellites_used": np.asarray(f.satellites_used)[kk].astype(np.uint8),
                "satellites_visible": np.asarray(f.satellites_visible)[kk].astype(np.uint8),
                **{name: np.asarray(getattr(f, name))[kk].astype(np.float32) for name in f32},
                "clock_bias_s": np.asarray(f.clock_bias_s, dtype=np.float64)[kk]}
            if m:
                sel = used[kk]  # (len(kk), n_sv): exactly m per row, in satellite order
                for name, dt in (("sv_prn", np.uint8), ("sv_elevation_deg", np.float32),
                                 ("sv_azimuth_deg", np.float32), ("sv_cn0_dbhz", np.float32), ("sv_used", bool),
                                 ("sv_healthy", bool)):
                    vals[name] = np.asarray(getattr(f, name))[kk][sel].reshape(kk.size, m).astype(dt)
            bag.write_fields(f"{self.base}/status", tk, layout, vals)


