"""Campaign runner: one campaign, one rosbag2, offline in one process or over the ROS graph.

``run_campaign(campaign, out_dir, mode='offline'|'ros', progress=callable) -> RunResult``.

Offline (no middleware): the dynamics fly the task (``hil_dynamics.models.sim.simulate``), every
sensor model of the campaign measures the whole flight with the campaign's faults, in segments of
``segment_s`` sim seconds (the models carry their state, so segments give the numbers of one
call), and each segment's messages are serialised in bulk (:class:`hil_faults.bag.CdrLayout`) and
written as blocks, then the bag is flushed, so chunks are in time order. The bag holds:

* ``/hil/truth`` (hil_msgs/VehicleState, every physics step, frame ``ned``);
* per sensor the faulted and clean topics of docs/contracts.md (``/hil/<imu>/imu`` and
  ``imu_clean``, ``temperature``; ``/hil/<mag>/mag`` and ``mag_clean``; ``/hil/<baro>/pressure``
  and ``pressure_clean``, ``temperature``; ``/hil/<gnss>/fix`` and ``fix_clean``, ``vel``,
  ``status``) and the per-sample ``/hil/<sensor>/label`` (hil_msgs/FaultLabel);
* ``/hil/faults/set`` (the campaign's FaultSet, revision 1, at t = 0) and ``/hil/faults/events``
  (``armed`` at 0, ``active`` at each onset, ``inactive`` at each window end; intermittent faults
  at every switch), as the fault_injector node publishes them;
* bag metadata (``custom_data``): ``hil.campaign_yaml`` (the campaign file text),
  ``hil.campaign_name``, ``hil.campaign_source``, ``hil.seed``, ``hil.mode``, ``hil.duration_s``.

Nothing in the bag depends on the wall clock or the host, so the same campaign and seed give the
same bag bytes. Message conventions (frames, covariances, which samples are published) are those of
the sensor nodes; :mod:`hil_faults.runner` mirrors them so both modes give the same payloads.

Random streams: the dynamics get the campaign seed; sensor ``<instance>`` gets
``numpy.random.default_rng(sensor_seed(seed, instance))`` (a SeedSequence keyed by the CRC-32 of the
instance name), the seed a sensor node is started with in ROS mode.
"""

from __future__ import annotations

import dataclasses
import math
import time
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_faults.bag import STORAGES, BagWriter, CdrLayout, blank, layout_of, stamp_fields
from hil_faults.errors import FaultError
from hil_faults.labels import write_labels
from hil_faults.models import catalog
from hil_faults.models.campaign import Campaign, load_campaign, parse_campaign
from hil_faults.models.fault import FaultCase

__all__ = [
    "MODES",
    "RunResult",
    "fault_events",
    "load",
    "run_campaign",
    "sensor_seed",
    "sim_kwargs",
]

MODES = ("offline", "ros")
Progress = Callable[[str, float, float], None]
"""``progress(stage, done_s, total_s)``: sim seconds done of the run's total, after each step."""

_FRD_TO_FLU = np.array([1.0, -1.0, -1.0])


# ====================================================================== result
@dataclass
class RunResult:
    """What one run produced (``sim_s`` sim seconds in ``wall_s`` wall seconds)."""

    bag_path: Path
    mode: str
    campaign: str
    seed: int
    sim_s: float
    wall_s: float
    messages: int
    faults: int
    topics: dict[str, int] = field(default_factory=dict)
    stages: dict[str, float] = field(default_factory=dict)  # wall seconds per stage

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.inf

    def summary(self) -> str:
        """The one-line summary ``hil run`` prints."""
        return (f"bag {self.bag_path}: {self.messages} messages on {len(self.topics)} topics, "
                f"{self.sim_s:g} s sim in {self.wall_s:.2f} s wall ({self.real_time_factor:.0f}x real time), "
                f"{self.faults} faults, mode {self.mode}, seed {self.seed}")


class _Clock:
    """Accumulates wall time per stage."""

    def __init__(self) -> None:
        self.stages: dict[str, float] = {}

    def __call__(self, stage: str) -> _Timer:
        return _Timer(self, stage)


class _Timer:
    def __init__(self, clock: _Clock, stage: str) -> None:
        self.clock, self.stage = clock, stage

    def __enter__(self) -> None:
        self.t0 = time.perf_counter()

    def __exit__(self, *exc: Any) -> None:
        self.clock.stages[self.stage] = self.clock.stages.get(self.stage, 0.0) + time.perf_counter() - self.t0


# ====================================================================== campaign -> models
def load(campaign: Campaign | str | Path) -> Campaign:
    """A Campaign from a Campaign, a file path, a name in config/campaigns, or YAML text."""
    if isinstance(campaign, Campaign):
        return campaign
    if isinstance(campaign, str) and "\n" in campaign:
        return parse_campaign(campaign)
    return load_campaign(campaign)


def sensor_seed(seed: int, instance: str) -> int:
    """The seed of sensor ``instance``'s generator in a campaign with ``seed`` (64-bit int)."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(zlib.crc32(instance.encode()),))
    return int(ss.generate_state(1, np.uint64)[0])


def sim_kwargs(c: Campaign) -> dict[str, Any]:
    """Keyword arguments of ``hil_dynamics.models.sim.simulate`` for campaign ``c``."""
    wind: dict[str, Any] = {"steady_ned_mps": list(c.wind.vel_ned_mps)}
    if c.wind.gust_std_mps > 0:
        wind["gust_sigma_mps"] = [c.wind.gust_std_mps] * 3
        wind["gust_tau_s"] = [c.wind.gust_tau_s] * 3
    ambient: dict[str, Any] = {}
    if c.ambient.temp_offset_degc:
        ambient["sea_level_temp_degc"] = 15.0 + c.ambient.temp_offset_degc
    if c.ambient.temp_profile:
        ambient["schedule"] = [list(p) for p in c.ambient.temp_profile]
    return {
        "vehicle": c.vehicle if isinstance(c.vehicle, str) else dict(c.vehicle),
        "task": _plain(c.task),
        "duration_s": float(c.duration_s),
        "rate_hz": float(c.physics_rate_hz),
        "seed": int(c.seed),
        "home_lla": (c.home.lat_deg, c.home.lon_deg, c.home.alt_m),
        "wind": wind,
        "ambient": ambient or None,
        "start_epoch_utc": c.start_epoch,
    }


def _plain(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    return x


def _sensor_model(name: str, spec: Any, faults: Sequence[FaultCase]) -> Any:
    from hil_sensors.models.config import load_chip

    cfg = load_chip(spec.chip)
    changes: dict[str, Any] = {}
    if spec.rate_hz:
        changes["rate_hz"] = float(spec.rate_hz)
    if spec.kind == "gnss" and spec.fidelity:
        changes["fidelity"] = spec.fidelity
    if changes:
        cfg = dataclasses.replace(cfg, **changes)
    if spec.kind == "imu":
        from hil_sensors.models.imu import ImuModel
        return ImuModel(cfg, name, faults)
    if spec.kind == "mag":
        from hil_sensors.models.mag import MagModel
        return MagModel(cfg, name, faults)
    if spec.kind == "baro":
        from hil_sensors.models.baro import BaroModel
        return BaroModel(cfg, name, faults)
    if spec.kind == "gnss":
        from hil_sensors.models.gnss import make_gnss_receiver
        return make_gnss_receiver(cfg, name, faults)
    raise FaultError(f"sensors.{name}.kind: {spec.kind!r}; allowed: {catalog.allowed(catalog.SENSOR_KINDS)}")


def _grid(rate_hz: float, duration_ns: int) -> NDArray[np.int64]:
    """Sample times ``k * period`` for ``k >= 1`` up to and including ``duration_ns``... minus the end.

    A sensor samples at ``k * period_ns`` (k = 1, 2, ...) while ``t < duration_ns``.
    """
    period = int(round(1e9 / rate_hz))
    n = (duration_ns - 1) // period
    return np.arange(1, n + 1, dtype=np.int64) * period


# ====================================================================== faults: set and events
def _fault_msg(f: FaultCase) -> Any:
    return blank("hil_msgs/msg/FaultCase", fault_id=f.fault_id, target=f.target, quantity=f.quantity,
                 axes_mask=int(f.axes_mask), layer=f.layer, mode=f.mode, magnitude=float(f.magnitude),
                 param_keys=list(f.params.keys()), param_values=np.array([float(v) for v in f.params.values()]),
                 profile=f.profile, profile_time_s=float(f.profile_time_s), onset_s=float(f.onset_s),
                 duration_s=float(f.duration_s), intermittency=f.intermittency, period_s=float(f.period_s),
                 duty=float(f.duty), rate_hz=float(f.rate_hz), seed=int(f.seed))


def _stamp(t_ns: int) -> Any:
    t = max(int(t_ns), 0)
    return blank("builtin_interfaces/msg/Time", sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)


_EVENT_CODES = {"armed": 0, "active": 1, "inactive": 2, "cleared": 3, "rejected": 4}


def fault_events(faults: Sequence[FaultCase], end_ns: int, *, armed_detail: str,
                 grid_ns: int = 1_000_000) -> list[tuple[int, str, FaultCase, str]]:
    """The fault_injector's events for a run of ``end_ns``: ``(t_ns, event, fault, detail)`` sorted.

    ``armed`` at 0 for every fault, then per fault its transitions before ``end_ns``: ``active``
    (``window open`` at the onset, ``intermittency on``), ``inactive`` (``intermittency off``,
    ``window closed`` at the end). Intermittency switches are found on a ``grid_ns`` grid and refined
    to the nanosecond by bisection (the node's rule), so switches closer than ``grid_ns`` merge.
    """
    out: list[tuple[int, int, str, FaultCase, str]] = []
    for i, f in enumerate(faults):
        out.append((0, i, "armed", f, armed_detail))
        onset = f.onset_ns
        if onset >= end_ns:
            continue
        end = f.end_ns
        stop = min(end, end_ns) if end is not None else end_ns
        if f.intermittency in ("", "none"):
            out.append((onset, i, "active", f, "window open"))
            if end is not None and end < end_ns:
                out.append((end, i, "inactive", f, "window closed"))
            continue
        t = np.arange(onset, stop, grid_ns, dtype=np.int64)
        act = f.active(t)
        state = False
        prev_t = onset - 1
        first = True
        for k in np.flatnonzero(np.diff(np.concatenate(([False], act))) != 0):
            new = bool(act[k])
            lo, hi = (int(t[k - 1]) if k > 0 else prev_t), int(t[k])
            ts = _switch(f, lo, hi, new)
            detail = ("window open" if first else "intermittency on") if new else "intermittency off"
            out.append((ts, i, "active" if new else "inactive", f, detail))
            first = first and not new
            state = new
        if end is not None and end < end_ns:
            if first:  # never active inside its window: the node still reports it opened
                out.append((onset, i, "active", f, "window open"))
            out.append((end, i, "inactive", f, "window closed"))
        _ = state
    out.sort(key=lambda e: (e[0], e[1]))
    return [(t, name, f, detail) for t, _, name, f, detail in out]


def _switch(f: FaultCase, lo_ns: int, hi_ns: int, new_active: bool) -> int:
    if new_active and lo_ns < f.onset_ns <= hi_ns and bool(f.active([f.onset_ns])[0]):
        return f.onset_ns
    while hi_ns - lo_ns > 1:
        mid = (lo_ns + hi_ns) // 2
        if bool(f.active([mid])[0]) == new_active:
            hi_ns = mid
        else:
            lo_ns = mid
    return hi_ns


def _write_faults(bag: BagWriter, c: Campaign, end_ns: int) -> None:
    from hil_faults.bag import QOS_LATCHED

    bag.add_topic("/hil/faults/set", "hil_msgs/msg/FaultSet", qos=QOS_LATCHED)
    bag.add_topic("/hil/faults/events", "hil_msgs/msg/FaultEvent")
    events = fault_events(c.faults, end_ns, armed_detail=f"from campaign {c.name}")
    for t, name, f, detail in [e for e in events if e[1] == "armed"]:
        bag.write("/hil/faults/events", t, blank(
            "hil_msgs/msg/FaultEvent", header=blank("std_msgs/msg/Header", stamp=_stamp(t)), t_ns=t,
            event=_EVENT_CODES[name], fault_id=f.fault_id, detail=detail, fault=_fault_msg(f)))
    bag.write("/hil/faults/set", 0, blank("hil_msgs/msg/FaultSet", header=blank("std_msgs/msg/Header"),
                                          revision=1, faults=[_fault_msg(f) for f in c.faults]))
    for t, name, f, detail in [e for e in events if e[1] != "armed"]:
        bag.write("/hil/faults/events", t, blank(
            "hil_msgs/msg/FaultEvent", header=blank("std_msgs/msg/Header", stamp=_stamp(t)), t_ns=t,
            event=_EVENT_CODES[name], fault_id=f.fault_id, detail=detail, fault=_fault_msg(f)))


# ====================================================================== message layouts
def _layout(msgtype: str, frame_id: str, store: Any, **values: Any) -> CdrLayout:
    return layout_of(msgtype, blank(msgtype, store, header=blank("std_msgs/msg/Header", store, frame_id=frame_id),
                                    **values), store)


def _truth_values(truth: Any, i0: int, i1: int) -> dict[str, Any]:
    from hil_dynamics.models.state import TRUTH_FIELDS

    t = truth.t_ns[i0:i1]
    vals: dict[str, Any] = {**stamp_fields(t)}
    for name in TRUTH_FIELDS:
        col = getattr(truth, name)[i0:i1]
        vals[name] = col.astype(np.uint64) if name == "t_ns" else col
    return vals


def _diag9(var: Any) -> NDArray[np.float64]:
    v = np.zeros(9)
    d = np.broadcast_to(np.asarray(var, dtype=float), (3,))
    v[[0, 4, 8]] = d
    return v


class _SensorWriter:
    """Per sensor instance: the model, its generator, its topics; writes one segment at a time."""

    def __init__(self, name: str, spec: Any, faults: Sequence[FaultCase], seed: int, bag: BagWriter) -> None:
        self.name, self.kind = name, spec.kind
        self.model = _sensor_model(name, spec, faults)
        self.rng = np.random.default_rng(sensor_seed(seed, name))
        self.rate_hz = float(self.model.rate_hz)
        self.bag = bag
        s = bag.store
        base = f"/hil/{name}"
        self.quantity = catalog.MAIN_QUANTITY[self.kind]
        if self.kind == "imu":
            cov_a, cov_g = _diag9(self.model.accel_variance), _diag9(self.model.gyro_variance)
            orient = np.zeros(9)
            orient[0] = -1.0  # REP 145: no orientation estimate
            self.imu = _layout("sensor_msgs/msg/Imu", name, s)
            self.imu_const = {"orientation.w": 1.0, "orientation_covariance": orient,
                              "linear_acceleration_covariance": cov_a, "angular_velocity_covariance": cov_g}
            self.temp = _layout("sensor_msgs/msg/Temperature", name, s)
            self.topics = {f"{base}/imu": "sensor_msgs/msg/Imu", f"{base}/imu_clean": "sensor_msgs/msg/Imu",
                           f"{base}/temperature": "sensor_msgs/msg/Temperature"}
        elif self.kind == "mag":
            self.mag = _layout("sensor_msgs/msg/MagneticField", name, s)
            self.mag_cov = _diag9(self.model.variance_t2)
            self.topics = {f"{base}/mag": "sensor_msgs/msg/MagneticField",
                           f"{base}/mag_clean": "sensor_msgs/msg/MagneticField"}
        elif self.kind == "baro":
            self.press = _layout("sensor_msgs/msg/FluidPressure", name, s)
            self.temp = _layout("sensor_msgs/msg/Temperature", name, s)
            self.topics = {f"{base}/pressure": "sensor_msgs/msg/FluidPressure",
                           f"{base}/pressure_clean": "sensor_msgs/msg/FluidPressure",
                           f"{base}/temperature": "sensor_msgs/msg/Temperature"}
        else:
            self.fix = _layout("sensor_msgs/msg/NavSatFix", name, s)
            self.vel = _layout("geometry_msgs/msg/TwistWithCovarianceStamped", name, s)
            self.topics = {f"{base}/fix": "sensor_msgs/msg/NavSatFix", f"{base}/fix_clean": "sensor_msgs/msg/NavSatFix",
                           f"{base}/vel": "geometry_msgs/msg/TwistWithCovarianceStamped",
                           f"{base}/status": "hil_msgs/msg/GnssStatus"}
        for topic, msgtype in self.topics.items():
            bag.add_topic(topic, msgtype)
        bag.add_topic(f"{base}/label", "hil_msgs/msg/FaultLabel")

    def write(self, truth: Any, t: NDArray[np.int64]) -> int:
        """Measure at ``t`` and write every topic; returns the messages written."""
        sample = self.model.measure(truth, t, self.rng)
        base = f"/hil/{self.name}"
        bag, n0 = self.bag, sum(self.bag.counts.values())
        if self.kind == "imu":
            ok = sample.valid
            for topic, vals, sel in ((f"{base}/imu", sample.faulted, ok), (f"{base}/imu_clean", sample.clean, None)):
                tt = t if sel is None else t[sel]
                acc = vals.accel_frd_mps2 if sel is None else vals.accel_frd_mps2[sel]
                gyr = vals.gyro_frd_radps if sel is None else vals.gyro_frd_radps[sel]
                bag.write_fields(topic, tt, self.imu, {**stamp_fields(tt), **self.imu_const,
                                                       "linear_acceleration": acc * _FRD_TO_FLU,
                                                       "angular_velocity": gyr * _FRD_TO_FLU})
            temp = sample.faulted.temp_degc
            tok = np.isfinite(temp)
            bag.write_fields(f"{base}/temperature", t[tok], self.temp,
                             {**stamp_fields(t[tok]), "temperature": temp[tok],
                              "variance": float(self.model.cfg.temperature.noise_degc ** 2)})
        elif self.kind == "mag":
            ok = sample.valid
            for topic, vals, tt in ((f"{base}/mag", sample.faulted[ok], t[ok]), (f"{base}/mag_clean", sample.clean, t)):
                bag.write_fields(topic, tt, self.mag, {**stamp_fields(tt), "magnetic_field": vals * _FRD_TO_FLU,
                                                       "magnetic_field_covariance": self.mag_cov})
        elif self.kind == "baro":
            ok = sample.valid
            var = self.model.variance_pa2
            for topic, vals, tt in ((f"{base}/pressure", sample.pressure_pa_faulted[ok], t[ok]),
                                    (f"{base}/pressure_clean", sample.pressure_pa_clean, t)):
                bag.write_fields(topic, tt, self.press, {**stamp_fields(tt), "fluid_pressure": vals, "variance": var})
            bag.write_fields(f"{base}/temperature", t[ok], self.temp,
                             {**stamp_fields(t[ok]), "temperature": sample.temp_degc_faulted[ok],
                              "variance": self.model.temp_variance_degc2})
        else:
            self._write_gnss(sample, t)
        lab = sample.labels
        write_labels(bag, f"{base}/label", t, lab.fault_ids, lab.modes, lab.active, target=self.name,
                     quantity=self.quantity, frame_id=self.name)
        return sum(bag.counts.values()) - n0

    def _write_gnss(self, sample: Any, t: NDArray[np.int64]) -> None:
        base = f"/hil/{self.name}"
        bag, cfg = self.bag, self.model.cfg if hasattr(self.model, "cfg") else None
        ok = sample.valid
        for topic, sol, sel in ((f"{base}/fix", sample.faulted, ok), (f"{base}/fix_clean", sample.clean, None)):
            idx = np.flatnonzero(sel) if sel is not None else np.arange(t.shape[0])
            tt = t[idx]
            fix = sol.fix_type[idx]
            has = (fix >= 2) & np.isfinite(sol.lat_deg[idx])
            cov = np.zeros((idx.size, 9))
            cov[:, 0] = cov[:, 4] = sol.h_acc_m[idx] ** 2 / 2.0
            cov[:, 8] = sol.v_acc_m[idx] ** 2
            bag.write_fields(topic, tt, self.fix, {
                **stamp_fields(tt), "status.status": np.where(has, 0, -1).astype(np.int8), "status.service": 1,
                "latitude": sol.lat_deg[idx], "longitude": sol.lon_deg[idx], "altitude": sol.alt_m[idx],
                "position_covariance": cov, "position_covariance_type": 2})
        idx = np.flatnonzero(ok)
        sol = sample.faulted
        v = sol.vel_ned_mps[idx]
        cov = np.zeros((idx.size, 36))
        s2 = sol.s_acc_mps[idx] ** 2 / 3.0
        cov[:, 0] = cov[:, 7] = cov[:, 14] = s2
        cov[:, 21] = cov[:, 28] = cov[:, 35] = -1.0  # no angular velocity
        bag.write_fields(f"{base}/vel", t[idx], self.vel, {
            **stamp_fields(t[idx]), "twist.twist.linear": np.stack([v[:, 1], v[:, 0], -v[:, 2]], axis=1),
            "twist.covariance": cov})
        _ = cfg
        s = bag.store
        for i in idx:
            active = [f for f, a in zip(sample.labels.fault_ids, sample.labels.active[:, i], strict=True) if a]
            used = int(sol.sv_prn.shape[1]) if sol.sv_prn.ndim == 2 else 0
            prn = sol.sv_prn[i] if used else np.zeros(0, np.uint8)
            keep = prn != 0
            msg = blank("hil_msgs/msg/GnssStatus", s, header=blank("std_msgs/msg/Header", s, stamp=_stamp(int(t[i])),
                                                                     frame_id=self.name),
                        t_ns=int(t[i]), fidelity=sample.fidelity, receiver_filter=sample.receiver_filter,
                        fix_type=int(sol.fix_type[i]), satellites_used=int(sol.satellites_used[i]),
                        satellites_visible=int(sol.satellites_visible[i]),
                        gdop=float(sol.gdop[i]), pdop=float(sol.pdop[i]), hdop=float(sol.hdop[i]),
                        vdop=float(sol.vdop[i]), tdop=float(sol.tdop[i]), h_acc_m=float(sol.h_acc_m[i]),
                        v_acc_m=float(sol.v_acc_m[i]), s_acc_mps=float(sol.s_acc_mps[i]),
                        clock_bias_s=float(sol.clock_bias_s[i]),
                        sv_prn=prn[keep].astype(np.uint8) if used else prn,
                        sv_elevation_deg=(sol.sv_elevation_deg[i][keep] if used else np.zeros(0)).astype(np.float32),
                        sv_azimuth_deg=(sol.sv_azimuth_deg[i][keep] if used else np.zeros(0)).astype(np.float32),
                        sv_cn0_dbhz=(sol.sv_cn0_dbhz[i][keep] if used else np.zeros(0)).astype(np.float32),
                        sv_used=np.asarray(sol.sv_used[i][keep] if used else [], dtype=bool),
                        sv_healthy=np.asarray(sol.sv_healthy[i][keep] if used else [], dtype=bool),
                        active_faults=active)
            bag.write(f"{base}/status", int(t[i]), msg)


# ====================================================================== offline
def _custom_data(c: Campaign, mode: str) -> dict[str, str]:
    return {"hil.campaign_name": c.name, "hil.campaign_source": str(c.source), "hil.campaign_yaml": c.text,
            "hil.seed": str(int(c.seed)), "hil.mode": mode, "hil.duration_s": repr(float(c.duration_s)),
            "hil.sensor_seeds": ",".join(f"{n}={sensor_seed(c.seed, n)}" for n in c.sensors)}


def _run_offline(c: Campaign, bag_path: Path, storage: str, progress: Progress | None, segment_s: float,
                 clock: _Clock) -> BagWriter:
    from hil_dynamics.models.sim import simulate

    duration_ns = int(round(c.duration_s * 1e9))
    with clock("dynamics"):
        truth = simulate(**sim_kwargs(c))
    if progress:
        progress("dynamics", c.duration_s, c.duration_s)
    bag = BagWriter(bag_path, storage=storage, custom_data=_custom_data(c, "offline")).open()
    try:
        with clock("faults"):
            _write_faults(bag, c, duration_ns)
        bag.add_topic("/hil/truth", "hil_msgs/msg/VehicleState")
        truth_layout = _layout("hil_msgs/msg/VehicleState", "ned", bag.store)
        with clock("sensor setup"):
            sensors = [_SensorWriter(name, spec, c.faults, c.seed, bag) for name, spec in c.sensors.items()]
            grids = [_grid(s.rate_hz, duration_ns) for s in sensors]
        seg_ns = max(int(round(segment_s * 1e9)), 1)
        for s0 in range(0, duration_ns, seg_ns):
            s1 = min(s0 + seg_ns, duration_ns)
            i0, i1 = np.searchsorted(truth.t_ns, [s0, s1])
            with clock("truth"):
                bag.write_fields("/hil/truth", truth.t_ns[i0:i1], truth_layout, _truth_values(truth, i0, i1))
            lo = int(np.searchsorted(truth.t_ns, s0 - 2_000_000_000))  # truth margin for the models' look-back
            hi = int(np.searchsorted(truth.t_ns, s1, side="right"))
            part = truth.slice(lo, hi)
            for sensor, grid in zip(sensors, grids, strict=True):
                t = grid[(grid >= s0) & (grid < s1)]
                if t.size:
                    with clock(sensor.name):
                        sensor.write(part, t)
            with clock("bag"):
                bag.flush()
            if progress:
                progress("offline", s1 * 1e-9, c.duration_s)
        with clock("bag"):
            bag.close()
    except BaseException:
        bag.abort()
        raise
    return bag


# ====================================================================== ROS graph
def _run_ros(c: Campaign, bag_path: Path, storage: str, progress: Progress | None, clock: _Clock) -> BagWriter:
    raise FaultError("mode 'ros': the ROS-graph run is not in this revision yet (needs the dynamics and "
                     "sensor nodes); use mode 'offline'")


# ====================================================================== entry point
def run_campaign(campaign: Campaign | str | Path, out_dir: str | Path, mode: str = "offline",
                 progress: Progress | None = None, *, storage: str = "mcap", segment_s: float = 10.0,
                 bag_name: str | None = None) -> RunResult:
    """Run ``campaign`` and record ``out_dir/<bag_name or campaign name>`` (a new rosbag2 directory)."""
    t_start = time.perf_counter()
    if mode not in MODES:
        raise FaultError(f"mode: {mode!r} is not one of {', '.join(MODES)}")
    if storage not in STORAGES:
        raise FaultError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
    if not segment_s > 0:
        raise FaultError(f"segment_s: {segment_s} must be > 0 s")
    clock = _Clock()
    with clock("campaign"):
        c = load(campaign)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag_path = out / (bag_name or _safe(c.name))
    if bag_path.exists():
        raise FaultError(f"bag path: {bag_path} exists already; choose another --out or remove it")
    if mode == "offline":
        bag = _run_offline(c, bag_path, storage, progress, segment_s, clock)
    else:
        bag = _run_ros(c, bag_path, storage, progress, clock)
    return RunResult(bag_path=bag_path, mode=mode, campaign=c.name, seed=int(c.seed), sim_s=float(c.duration_s),
                     wall_s=time.perf_counter() - t_start, messages=sum(bag.counts.values()), faults=len(c.faults),
                     topics=dict(bag.counts), stages=dict(clock.stages))


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name) or "run"
