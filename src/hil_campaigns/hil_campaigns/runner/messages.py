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
from hil_dynamics.models.state import TRUTH_FIELDS, TruthBatch
from hil_sensors.conversions import (
    LABEL_QUANTITY,
    SV_FIELDS,
    Columns,
    Ragged,
    baro_columns,
    gnss_columns,
    imu_batch_columns,
    imu_columns,
    imu_temperature_columns,
    mag_columns,
)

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


class SensorTopics:
    """One sensor instance's topics in a bag: ``write(sample, t)`` writes a segment's messages of every
    topic of the instance, as its hil_sensors node publishes them.

    The message content (which samples are published, NaN and covariance ``[-1, 0, ...]`` for
    undelivered quantities, frames, variances, the IMU temperature decimation) is the column
    builders' of ``hil_sensors.conversions``, the functions the nodes build their messages with;
    this class only lays the columns out as CDR blocks. A topic the bag does not record (a record
    profile's choice, ``BagWriter.records``) is not built at all.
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
                     quantity=LABEL_QUANTITY[self.kind], frame_id=self.name)

    def _put(self, sfx: str, layout: CdrLayout, cols: Columns) -> None:
        if not self.bag.records(f"{self.base}/{sfx}"):
            return
        fields = {k: v for k, v in cols.fields.items() if not isinstance(v, Ragged)}
        self.bag.write_fields(f"{self.base}/{sfx}", cols.t_ns, layout,
                              {**stamp_fields(cols.t_ns), **cols.const, **fields})

    def _write_imu(self, sample: Any, t: NDArray[np.int64]) -> None:
        m = self.model
        imu, clean = imu_columns(sample, m.accel_variance, m.gyro_variance)
        self._put("imu", self.imu, imu)
        if self.bag.records(f"{self.base}/batch"):
            self._write_batch(imu_batch_columns(sample, imu.rows, m.gyro_dt_ns, m.accel_dt_ns))
        self._put("imu_clean", self.imu, clean)
        self._put("temperature", self.temp, imu_temperature_columns(sample, m.period_ns, self.temp_every,
                                                                    self.temp_var))

    def _write_batch(self, cols: Columns) -> None:
        """hil_msgs/ImuBatch in groups of equal (gyro, accel) sample counts, each group one layout."""
        if not len(cols):
            return
        g, a = cols.fields["gyro_frd_radps"], cols.fields["accel_frd_mps2"]
        topic, s = f"{self.base}/batch", self.bag.store
        for n_g, n_a in sorted(set(zip(g.counts.tolist(), a.counts.tolist(), strict=True))):
            sel = np.flatnonzero((g.counts == n_g) & (a.counts == n_a))
            lay = layout("hil_msgs/msg/ImuBatch", self.name, s, gyro_frd_radps=np.zeros(3 * n_g, np.float32),
                         accel_frd_mps2=np.zeros(3 * n_a, np.float32))
            t = cols.t_ns[sel]
            vals: dict[str, Any] = {**stamp_fields(t), **cols.const, "t0_ns": cols.fields["t0_ns"][sel],
                                    "temp_degc": cols.fields["temp_degc"][sel]}
            if n_g:
                vals["gyro_frd_radps"] = g.block(sel, n_g)
            if n_a:
                vals["accel_frd_mps2"] = a.block(sel, n_a)
            self.bag.write_fields(topic, t, lay, vals)

    def _write_mag(self, sample: Any, t: NDArray[np.int64]) -> None:
        mag, clean = mag_columns(sample, self.model.variance_t2)
        self._put("mag", self.mag, mag)
        self._put("mag_clean", self.mag, clean)

    def _write_baro(self, sample: Any, t: NDArray[np.int64]) -> None:
        p, clean, temp = baro_columns(sample, self.model.variance_pa2, self.model.temp_variance_degc2)
        self._put("pressure", self.press, p)
        self._put("pressure_clean", self.press, clean)
        self._put("temperature", self.temp, temp)

    def _write_gnss(self, sample: Any, t: NDArray[np.int64]) -> None:
        fix, clean, vel, status = gnss_columns(sample)
        self._put("fix", self.fix, fix)
        self._put("fix_clean", self.fix, clean)
        self._put("vel", self.vel, vel)
        self._write_gnss_status(status)

    def _write_gnss_status(self, cols: Columns) -> None:
        """hil_msgs/GnssStatus: per-satellite sequences and the active fault ids vary, so the messages
        go in groups of equal (satellites used, active faults), each group one fixed layout."""
        if not len(cols):
            return
        s, f = self.bag.store, cols.fields
        groups: dict[tuple[int, tuple[str, ...]], list[int]] = {}
        for k, key in enumerate(zip(f["sv_prn"].counts.tolist(), f["active_faults"], strict=True)):
            groups.setdefault(key, []).append(k)
        fixed = {k: v for k, v in f.items() if not isinstance(v, Ragged) and k != "active_faults"}
        for (m, faults), ks in groups.items():
            kk = np.asarray(ks, dtype=np.intp)
            lay = layout("hil_msgs/msg/GnssStatus", self.name, s, **cols.const, active_faults=list(faults),
                         **{name: np.zeros(m, dt) for name, dt in SV_FIELDS})
            tk = cols.t_ns[kk]
            vals: dict[str, Any] = {**stamp_fields(tk), **{k: v[kk] for k, v in fixed.items()}}
            if m:
                for name, _ in SV_FIELDS:
                    vals[name] = f[name].block(kk, m)
            self.bag.write_fields(f"{self.base}/status", tk, lay, vals)
