"""Campaign runner: one campaign, one rosbag2, offline in one process or over the ROS graph.

``run_campaign(campaign, out_dir, mode='offline'|'ros', progress=callable) -> RunResult``.

Offline (no middleware): the dynamics fly the task (``hil_dynamics.models.sim.simulate``), every
sensor model of the campaign measures the whole flight with the campaign's faults, in segments of
``segment_s`` sim seconds (the models carry their state, so segments give the numbers of one
call), and each segment's messages are serialised in bulk (:class:`hil_campaigns.bag.CdrLayout`) and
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
the sensor nodes; :mod:`hil_campaigns.runner` mirrors them so both modes give the same payloads.

Random streams: the dynamics get the campaign seed; sensor ``<instance>`` gets
``numpy.random.default_rng(sensor_seed(seed, instance))`` (a SeedSequence keyed by the CRC-32 of the
instance name), the seed a sensor node is started with in ROS mode.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_campaigns.bag import STORAGES, BagWriter, CdrLayout, blank, layout_of, stamp_fields
from hil_campaigns.campaign import Campaign, load_campaign, parse_campaign
from hil_campaigns.closedloop import ClosedLoopFlight, fly, write_dut_topics
from hil_campaigns.errors import CampaignError
from hil_campaigns.labels import write_labels
from hil_campaigns.outcome import RunSummary, classify
from hil_dynamics.models.sim import WindModel
from hil_faults.models import catalog
from hil_faults.models.fault import FaultCase

__all__ = [
    "MODES",
    "FrameHook",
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

FrameHook = Callable[[str, str, Any, NDArray[np.int64]], Any]
"""``frames(instance, kind, sample, t_ns) -> iterable of raw frames`` for the offline run's bus frames.

Called once per sensor and segment with the model's sample batch; each frame has the fields of
``hil_msgs/RawFrame`` without the header as attributes (``t_ns, chip, instance, bus, direction,
sequence, data, clean_data, fault_mask, fault_ids``: hil_adapter_bridge's ``RawFrameRecord``). The
frames go to ``/hil/bridge/raw`` stamped with their ``t_ns``.
"""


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
                f"{self.sim_s:g} s sim in {self.wall_s:.2f} s wall ({self.real_time_factor:.3g}x real time), "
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
    """The seed of sensor ``instance``'s generator in a campaign with ``seed`` (62-bit int)."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(zlib.crc32(instance.encode()),))
    return int(ss.generate_state(1, np.uint64)[0]) >> 2  # a sensor node's seed parameter is < 2**62


def sim_kwargs(c: Campaign) -> dict[str, Any]:
    """Keyword arguments of ``hil_dynamics.models.sim.simulate`` for campaign ``c``."""
    wind = _plain(c.data.get("wind") or {})  # the campaign's block as written: one wind schema (WindModel)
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


class _TruthCache:
    """The last flights flown in this process, so runs that fly the same flight share it.

    A sweep over fault parameters (magnitude, onset, sensor, mode) flies one flight many times: the
    sensor faults do not act on the dynamics offline (the controller flies on true state). The key
    is the canonical JSON of :func:`sim_kwargs` with the seed left out when the wind has no gusts
    (the gust noise is the only thing the dynamics draw), plus the very Airframe object the vehicle
    loads to (``load_airframe`` caches per file path and modification time, so an edited file is a
    new object and a miss). A hit returns the same read-only TruthBatch a fresh ``simulate`` gives
    bit for bit (tests compare the bags).
    """

    def __init__(self, size: int = 2) -> None:
        self.size = size
        self._entries: list[tuple[str, Any, Any]] = []
        self._encoded: dict[tuple[int, int, int, str, bytes], NDArray[np.uint8]] = {}
        self.hits = self.misses = 0

    @staticmethod
    def key(kw: Mapping[str, Any]) -> str:
        import json

        kk = dict(kw)
        if not any(WindModel.from_mapping(kk["wind"]).gust_std_mps):
            kk["seed"] = None
        return json.dumps(kk, sort_keys=True, default=repr)

    def simulate(self, kw: Mapping[str, Any]) -> Any:
        from hil_dynamics.models.airframe import load_airframe
        from hil_dynamics.models.sim import simulate

        key, airframe = self.key(kw), load_airframe(kw["vehicle"])
        for k, a, truth in self._entries:
            if k == key and a is airframe:
                self.hits += 1
                return truth
        self.misses += 1
        truth = simulate(**{**kw, "vehicle": airframe})
        for arr in vars(truth).values():
            if isinstance(arr, np.ndarray):
                arr.flags.writeable = False  # shared by every run that hits
        self._entries = [(key, airframe, truth), *self._entries][: self.size]
        live = {id(e[2]) for e in self._entries}
        self._encoded = {k: v for k, v in self._encoded.items() if k[0] in live}
        return truth

    def encoded(self, truth: Any, i0: int, i1: int, layout: CdrLayout) -> NDArray[np.uint8]:
        """The ``/hil/truth`` CDR payloads of rows ``i0:i1``: encoded once per cached flight and layout
        (runs sharing a flight write the same truth messages)."""
        key = (id(truth), i0, i1, layout.msgtype, layout.template)
        hit = self._encoded.get(key)
        if hit is None:
            hit = layout.encode(_truth_values(truth, i0, i1))
            if any(e[2] is truth for e in self._entries):
                hit.flags.writeable = False
                self._encoded[key] = hit
        return hit

    def clear(self) -> None:
        self._entries = []
        self._encoded = {}
        self.hits = self.misses = 0


truth_cache = _TruthCache()


def _plain(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    return x


@functools.lru_cache(maxsize=64)
def _chip(path: str, mtime_ns: int) -> Any:
    from hil_sensors.models.config import load_chip

    return load_chip(path)


def _load_chip(chip: str) -> Any:
    """A chip file's config, parsed once per process and file version (runs of a sweep share it)."""
    from hil_sensors.models.config import find_chip_file

    path = find_chip_file(chip)
    return _chip(str(path), path.stat().st_mtime_ns)


def _sensor_model(name: str, spec: Any, faults: Sequence[FaultCase], start_epoch_utc: str | None = None) -> Any:
    cfg = _load_chip(spec.chip)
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
        from hil_sensors.models.gnss_receivers import make_gnss_receiver
        return make_gnss_receiver(cfg, name, faults, start_epoch_utc=start_epoch_utc)
    raise CampaignError(f"sensors.{name}.kind: {spec.kind!r}; allowed: {catalog.allowed(catalog.SENSOR_KINDS)}")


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
    from hil_campaigns.bag import QOS_LATCHED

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


class _SensorWriter:
    """One sensor instance offline: its model, generator and topics, as its hil_sensors node publishes.

    Mirrors ``hil_sensors.nodes`` + ``hil_sensors.conversions`` message for message (which samples
    are published, NaN and covariance ``[-1, 0, ...]`` for undelivered quantities, frames, variances,
    the IMU temperature decimation), in bulk.
    """

    def __init__(self, name: str, spec: Any, faults: Sequence[FaultCase], seed: int, bag: BagWriter,
                 temperature_decimation: int = 10, start_epoch_utc: str | None = None) -> None:
        self.name, self.kind = name, spec.kind
        self.model = _sensor_model(name, spec, faults, start_epoch_utc)
        self.rng = np.random.default_rng(sensor_seed(seed, name))
        self.rate_hz = float(self.model.rate_hz)
        self.period_ns = int(round(1e9 / self.rate_hz))
        self.temp_every = int(temperature_decimation)
        self.bag = bag
        self.base = f"/hil/{name}"
        s = bag.store
        if self.kind == "imu":
            self.imu = _layout("sensor_msgs/msg/Imu", name, s)
            self.temp = _layout("sensor_msgs/msg/Temperature", name, s)
            t = self.model.cfg.temperature
            self.temp_var = t.noise_degc ** 2 + t.lsb_degc ** 2 / 12.0
            topics = {"imu": "sensor_msgs/msg/Imu", "imu_clean": "sensor_msgs/msg/Imu", "batch": "hil_msgs/msg/ImuBatch",
                      "temperature": "sensor_msgs/msg/Temperature"}
        elif self.kind == "mag":
            self.mag = _layout("sensor_msgs/msg/MagneticField", name, s)
            topics = {"mag": "sensor_msgs/msg/MagneticField", "mag_clean": "sensor_msgs/msg/MagneticField"}
        elif self.kind == "baro":
            self.press = _layout("sensor_msgs/msg/FluidPressure", name, s)
            self.temp = _layout("sensor_msgs/msg/Temperature", name, s)
            topics = {"pressure": "sensor_msgs/msg/FluidPressure", "pressure_clean": "sensor_msgs/msg/FluidPressure",
                      "temperature": "sensor_msgs/msg/Temperature"}
        else:
            self.fix = _layout("sensor_msgs/msg/NavSatFix", name, s)
            self.vel = _layout("geometry_msgs/msg/TwistWithCovarianceStamped", name, s)
            topics = {"fix": "sensor_msgs/msg/NavSatFix", "fix_clean": "sensor_msgs/msg/NavSatFix",
                      "vel": "geometry_msgs/msg/TwistWithCovarianceStamped", "status": "hil_msgs/msg/GnssStatus"}
        topics["label"] = "hil_msgs/msg/FaultLabel"
        for sfx, msgtype in topics.items():
            bag.add_topic(f"{self.base}/{sfx}", msgtype)

    def grid(self, last_truth_ns: int) -> NDArray[np.int64]:
        """The node's sample times: ``k * period`` from t = 0 up to the last truth sample."""
        return np.arange(0, last_truth_ns // self.period_ns + 1, dtype=np.int64) * self.period_ns

    def write(self, truth: Any, t: NDArray[np.int64], clock: _Clock, frames: FrameHook | None = None) -> None:
        """Measure at ``t`` and write every topic of the segment (stages ``<name> model`` / ``messages``)."""
        with clock(f"{self.name} model"):
            sample = self.model.measure(truth, t, self.rng)
        if frames is not None:
            with clock("bus frames"):
                _write_frames(self.bag, frames(self.name, self.kind, sample, t))
        with clock(f"{self.name} messages"):
            getattr(self, f"_write_{self.kind}")(sample, t)
            lab = sample.labels
            write_labels(self.bag, f"{self.base}/label", t, lab.fault_ids, lab.modes, lab.active, target=self.name,
                         quantity=_LABEL_QUANTITY[self.kind], frame_id=self.name)

    def _write_imu(self, sample: Any, t: NDArray[np.int64]) -> None:
        from hil_dynamics.models.frames import frd_to_flu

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
        from hil_dynamics.models.frames import frd_to_flu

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
        from hil_dynamics.models.frames import ned_to_enu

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


def _write_frames(bag: BagWriter, frames: Any) -> None:
    bag.add_topic("/hil/bridge/raw", "hil_msgs/msg/RawFrame")
    s = bag.store
    for f in frames:
        t = int(f.t_ns)
        bag.write("/hil/bridge/raw", t, blank(
            "hil_msgs/msg/RawFrame", s, header=blank("std_msgs/msg/Header", s, stamp=_stamp(t)), t_ns=t,
            chip=str(f.chip), instance=int(f.instance), bus=str(f.bus), direction=int(f.direction),
            sequence=int(f.sequence), data=np.frombuffer(bytes(f.data), np.uint8),
            clean_data=np.frombuffer(bytes(f.clean_data), np.uint8),
            fault_mask=np.frombuffer(bytes(f.fault_mask), np.uint8), fault_ids=[str(x) for x in f.fault_ids]))


# ====================================================================== offline
def _custom_data(c: Campaign, mode: str) -> dict[str, str]:
    return {"hil.campaign_name": c.name, "hil.campaign_source": str(c.source), "hil.campaign_yaml": c.text,
            "hil.seed": str(int(c.seed)), "hil.mode": mode, "hil.duration_s": repr(float(c.duration_s)),
            "hil.sensor_seeds": ",".join(f"{n}={sensor_seed(c.seed, n)}" for n in c.sensors)}


def _sensor_factory(c: Campaign) -> Callable[[str], tuple[Any, np.random.Generator, int]]:
    """Fresh sensor models with the run's generators, as the recording pass builds them."""
    def make(name: str) -> tuple[Any, np.random.Generator, int]:
        model = _sensor_model(name, c.sensors[name], c.faults, c.start_epoch or None)
        return model, np.random.default_rng(sensor_seed(c.seed, name)), int(round(1e9 / float(model.rate_hz)))
    return make


def _fly(c: Campaign, progress: Progress | None) -> tuple[ClosedLoopFlight, RunSummary]:
    """The closed-loop flight of ``c`` and its summary (against the fault-free twin when asked)."""
    flight = fly(c, c.dut, sim_kwargs(c), _sensor_factory(c), progress=progress)
    twin = None
    if c.dut.twin and c.faults:
        clean = dataclasses.replace(c, faults=())
        twin = fly(clean, c.dut, sim_kwargs(clean), _sensor_factory(clean))
    elif c.dut.twin:
        twin = flight
    return flight, classify(flight, twin, c.faults)


def _run_offline(c: Campaign, bag_path: Path, storage: str, progress: Progress | None, segment_s: float,
                 clock: _Clock, frames: FrameHook | None = None) -> BagWriter:
    duration_ns = int(round(c.duration_s * 1e9))
    flight = None
    if c.dut.closed_loop:
        with clock("closed loop"):
            flight, summary = _fly(c, progress)
        truth = flight.truth
    else:
        with clock("dynamics"):
            truth = truth_cache.simulate(sim_kwargs(c))
    if progress:
        progress("dynamics", c.duration_s, c.duration_s)
    bag = BagWriter(bag_path, storage=storage, custom_data=_custom_data(c, "offline")).open()
    try:
        if flight is not None:
            bag.set_custom_data("hil.run_summary", summary.to_json())
            with clock("dut messages"):
                write_dut_topics(bag, flight)
        with clock("faults"):
            _write_faults(bag, c, duration_ns)
        bag.add_topic("/hil/truth", "hil_msgs/msg/VehicleState")
        truth_layout = _layout("hil_msgs/msg/VehicleState", "ned", bag.store)
        with clock("sensor setup"):
            sensors = [_SensorWriter(name, spec, c.faults, c.seed, bag, start_epoch_utc=c.start_epoch or None) for name, spec in c.sensors.items()]
            grids = [s.grid(int(truth.t_ns[-1])) for s in sensors]
        seg_ns = max(int(round(segment_s * 1e9)), 1)
        for s0 in range(0, duration_ns, seg_ns):
            s1 = min(s0 + seg_ns, duration_ns)
            i0, i1 = np.searchsorted(truth.t_ns, [s0, s1])
            with clock("truth messages"):
                bag.write_block("/hil/truth", truth.t_ns[i0:i1], truth_cache.encoded(truth, i0, i1, truth_layout))
            lo = int(np.searchsorted(truth.t_ns, s0 - 2_000_000_000))  # truth margin for the models' look-back
            hi = int(np.searchsorted(truth.t_ns, s1, side="right"))
            part = truth.slice(lo, hi)
            for sensor, grid in zip(sensors, grids, strict=True):
                t = grid[(grid >= s0) & (grid < s1)]
                if t.size:
                    sensor.write(part, t, clock, frames)
            with clock("bag write"):
                bag.flush()
            if progress:
                progress("offline", s1 * 1e-9, c.duration_s)
        with clock("bag write"):
            bag.close()
    except BaseException:
        bag.abort()
        raise
    return bag


# ====================================================================== ROS graph
def _ros_campaign_file(c: Campaign, directory: Path) -> Path:
    """A self-contained campaign file whose faults load to exactly ``c.faults`` (ids, seeds explicit)."""
    import yaml

    data = _plain(dict(c.data))
    data.pop("base", None)
    data["seed"] = int(c.seed)
    data["duration_s"] = float(c.duration_s)
    data["faults"] = [f.to_dict(compact=False) for f in c.faults]
    path = directory / f"{_safe(c.name)}.campaign.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    if load_campaign(path).faults != c.faults:  # pragma: no cover - the loader would have to change
        raise CampaignError(f"{path}: the written campaign does not load to the same faults")
    return path


def _ros_topics(c: Campaign) -> dict[str, str]:
    """The recorded topics of a ROS run: the offline run's topic set."""
    topics = {"/hil/truth": "hil_msgs/msg/VehicleState", "/hil/faults/set": "hil_msgs/msg/FaultSet",
              "/hil/faults/events": "hil_msgs/msg/FaultEvent"}
    per_kind = {
        "imu": {"imu": "sensor_msgs/msg/Imu", "imu_clean": "sensor_msgs/msg/Imu", "batch": "hil_msgs/msg/ImuBatch",
                "temperature": "sensor_msgs/msg/Temperature"},
        "mag": {"mag": "sensor_msgs/msg/MagneticField", "mag_clean": "sensor_msgs/msg/MagneticField"},
        "baro": {"pressure": "sensor_msgs/msg/FluidPressure", "pressure_clean": "sensor_msgs/msg/FluidPressure",
                 "temperature": "sensor_msgs/msg/Temperature"},
        "gnss": {"fix": "sensor_msgs/msg/NavSatFix", "fix_clean": "sensor_msgs/msg/NavSatFix",
                 "vel": "geometry_msgs/msg/TwistWithCovarianceStamped", "status": "hil_msgs/msg/GnssStatus"},
    }
    for name, spec in c.sensors.items():
        for sfx, msgtype in {**per_kind[spec.kind], "label": "hil_msgs/msg/FaultLabel"}.items():
            topics[f"/hil/{name}/{sfx}"] = msgtype
    return topics


class _PublishCounter:
    """Counts what the nodes of the run publish, per topic (a thin wrapper on ``Publisher.publish``)."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = {}

    def wrap(self, node: Any, initial: Mapping[str, int] | None = None) -> None:
        for pub in list(node.publishers):
            topic = pub.topic_name
            if not topic.startswith("/hil/"):
                continue
            self.counts[topic] = self.counts.get(topic, 0) + int((initial or {}).get(topic, 0))
            orig = pub.publish

            def publish(msg: Any, _orig: Any = orig, _topic: str = topic) -> None:
                _orig(msg)
                self.counts[_topic] += 1

            pub.publish = publish


def _run_ros(c: Campaign, bag_path: Path, storage: str, progress: Progress | None, clock: _Clock,
             domain_id: int | None = None, timeout_s: float | None = None) -> BagWriter:
    """The node graph in one process on one SingleThreadedExecutor, paced so nothing is dropped.

    Nodes: recorder (every topic of the offline run, log time = header stamp), fault_injector (the
    campaign), one hil_sensors node per sensor (seed ``sensor_seed``, reliable QoS, sim time) and
    dynamics_node (lockstep, built-in controller, stops at ``duration_s``). The dynamics' timer
    starts once every sensor model holds the FaultSet, and is held whenever a recorded topic or the
    IMU has more than ``_MAX_LAG`` messages in flight (the subscriptions keep 100): no message is
    lost, so the models see the offline run's inputs. The run ends when the recorder has every
    message each node published.
    """
    import yaml

    from hil_common.rosenv import ensure_loopback_discovery

    ensure_loopback_discovery()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from hil_campaigns.nodes.recorder import Recorder
    from hil_dynamics.nodes.dynamics_node import DynamicsNode
    from hil_faults.nodes.fault_injector import FaultInjector
    from hil_sensors.models.config import load_chip
    from hil_sensors.nodes.baro_node import BaroNode
    from hil_sensors.nodes.gnss_node import GnssNode
    from hil_sensors.nodes.imu_node import ImuNode
    from hil_sensors.nodes.mag_node import MagNode

    kw = sim_kwargs(c)
    if not isinstance(kw["vehicle"], str):
        raise CampaignError("vehicle: mode 'ros' needs a vehicle name from config/vehicles (dynamics_node takes a name)")
    for name, spec in c.sensors.items():
        if spec.kind == "gnss" and spec.fidelity and load_chip(spec.chip).fidelity != spec.fidelity:
            raise CampaignError(f"sensors.{name}.fidelity: {spec.fidelity!r} differs from the chip file's; "
                             "gnss_node takes the fidelity from the chip file (mode 'ros')")
    duration_ns = int(round(c.duration_s * 1e9))
    steps = int(round(c.duration_s * c.physics_rate_hz))
    last_truth_ns = int(round((steps - 1) * 1e9 / c.physics_rate_hz))
    deadline = time.monotonic() + (timeout_s if timeout_s is not None else 120.0 + 200.0 * c.duration_s)
    campaign_file = _ros_campaign_file(c, bag_path.parent)
    topics = _ros_topics(c)
    sim = [Parameter("use_sim_time", value=True)]

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    nodes: list[Any] = []
    executor = SingleThreadedExecutor(context=context)
    recorder = None
    try:
        with clock("ros setup"):
            # no parameter services: 6 services per node would be in every wait set of the executor
            lean = {"context": context, "start_parameter_services": False}
            recorder = Recorder(**lean, custom_data=_custom_data(c, "ros"), parameter_overrides=[
                Parameter("output", value=str(bag_path)), Parameter("storage", value=storage),
                Parameter("types", value=[f"{t}={m}" for t, m in topics.items()]), Parameter("topics", value=[""]),
                Parameter("stamp_source", value="header"), Parameter("status_period_s", value=0.0), *sim])
            nodes.append(recorder)
            counter = _PublishCounter()
            injector = FaultInjector(**lean, parameter_overrides=[
                Parameter("campaign", value=str(campaign_file)), *sim])
            nodes.append(injector)
            counter.wrap(injector, {"/hil/faults/set": 1, "/hil/faults/events": len(c.faults)})
            classes = {"imu": ImuNode, "mag": MagNode, "baro": BaroNode, "gnss": GnssNode}
            sensors = []
            have_faults: set[str] = set()
            for name, spec in c.sensors.items():
                node = classes[spec.kind](**lean, cli_args=["--ros-args", "-r", f"__node:={name}"],
                                          parameter_overrides=[
                    Parameter("instance", value=name), Parameter("chip", value=spec.chip),
                    Parameter("rate_hz", value=float(spec.rate_hz or 0.0)),
                    Parameter("seed", value=sensor_seed(c.seed, name)), *sim,
                    *([Parameter("start_epoch_utc", value=str(c.start_epoch or ""))] if spec.kind == "gnss" else [])])
                orig = node.model.set_faults

                def set_faults(faults: Any, _orig: Any = orig, _name: str = name) -> None:
                    _orig(faults)
                    have_faults.add(_name)

                node.model.set_faults = set_faults
                counter.wrap(node)
                sensors.append(node)
                nodes.append(node)
            dyn = DynamicsNode(**lean, parameter_overrides=[
                Parameter("vehicle", value=kw["vehicle"]), Parameter("rate_hz", value=kw["rate_hz"]),
                Parameter("home_lat_deg", value=float(c.home.lat_deg)),
                Parameter("home_lon_deg", value=float(c.home.lon_deg)),
                Parameter("home_alt_m", value=float(c.home.alt_m)),
                Parameter("task", value=yaml.safe_dump(kw["task"])), Parameter("seed", value=int(c.seed)),
                Parameter("mode", value="lockstep"), Parameter("wind", value=yaml.safe_dump(kw["wind"])),
                Parameter("ambient", value=yaml.safe_dump(kw["ambient"]) if kw["ambient"] else ""),
                Parameter("start_epoch_utc", value=str(kw["start_epoch_utc"] or "")),
                Parameter("use_external_actuators", value="false"), Parameter("odom_rate_hz", value=0.0),
                Parameter("max_speed_factor", value=1.0), Parameter("duration_s", value=float(c.duration_s))])
            dyn.timer.cancel()
            nodes.append(dyn)
            counter.wrap(dyn)
            for node in nodes:
                executor.add_node(node)
        grids = {node.instance: _grid_len(node.period_ns, last_truth_ns) for node in sensors}
        imu_nodes = [n for n in sensors if n.KIND == "imu"]

        watched = [t for t in counter.counts if t in topics]

        def lag() -> int:
            rec, pub = recorder.counts, counter.counts
            worst = max((pub[t] - rec.get(t, 0) for t in watched), default=0)
            for node in imu_nodes:  # the IMU samples every truth step: its backlog in truth messages
                worst = max(worst, dyn.steps - node.samples_published)
            return worst

        with clock("ros run"):
            _spin_until(executor, lambda: len(have_faults) == len(sensors)
                        and recorder.counts.get("/hil/faults/set", 0) >= 1, deadline,
                        "the sensor nodes did not get the FaultSet")
            dyn.timer.reset()
            held = False
            last_report = -1.0
            while True:
                executor.spin_once(timeout_sec=0.001)  # one callback, then the backlog check
                backlog = lag()
                if not held and backlog > _MAX_LAG:
                    dyn.timer.cancel()
                    held = True
                elif held and backlog <= _RESUME_LAG:
                    dyn.timer.reset()
                    held = False
                t_s = dyn.sim.t_ns * 1e-9
                if progress and t_s - last_report >= 0.05 * c.duration_s:
                    last_report = t_s
                    progress("ros", min(t_s, c.duration_s), c.duration_s)
                if dyn.sim.t_ns >= duration_ns - 1 and dyn.steps >= steps and backlog == 0 and all(
                        node.samples_published >= grids[node.instance] for node in sensors):
                    break
                if time.monotonic() > deadline:
                    raise CampaignError(f"mode 'ros': the graph stalled at t = {t_s:.3f} s (backlog {backlog}; "
                                     f"recorded {sum(recorder.counts.values())} of {sum(counter.counts.values())})")
            _spin_until(executor, lambda: all(recorder.counts.get(t, 0) >= n for t, n in counter.counts.items()
                                              if t in topics), deadline, "the recorder did not get every message")
        if progress:
            progress("ros", c.duration_s, c.duration_s)
        with clock("bag write"):
            recorder.close()
        return recorder.bag
    finally:
        executor.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown(context=context)


_MAX_LAG = 30  # messages in flight per topic before the dynamics are held (subscriptions keep 100)
_RESUME_LAG = 5


def _grid_len(period_ns: int, last_truth_ns: int) -> int:
    return last_truth_ns // period_ns + 1


def _spin_until(executor: Any, condition: Callable[[], bool], deadline: float, what: str) -> None:
    while not condition():
        if time.monotonic() > deadline:
            raise CampaignError(f"mode 'ros': {what} in time")
        executor.spin_once(timeout_sec=0.01)


# ====================================================================== entry point
def run_campaign(campaign: Campaign | str | Path, out_dir: str | Path, mode: str = "offline",
                 progress: Progress | None = None, *, storage: str = "mcap", segment_s: float = 10.0,
                 bag_name: str | None = None, domain_id: int | None = None,
                 frames: FrameHook | None = None) -> RunResult:
    """Run ``campaign`` and record ``out_dir/<bag_name or campaign name>`` (a new rosbag2 directory).

    ``segment_s``: offline batch length; ``domain_id``: ROS domain of a ROS-mode run (default:
    ``ROS_DOMAIN_ID``). ``progress(stage, done_s, total_s)`` is called as sim time advances.
    ``frames``: an offline bus-frame hook (:data:`FrameHook`, e.g. a chip emulator of
    hil_adapter_bridge); its frames are recorded on ``/hil/bridge/raw``.
    """
    t_start = time.perf_counter()
    if mode not in MODES:
        raise CampaignError(f"mode: {mode!r} is not one of {', '.join(MODES)}")
    if storage not in STORAGES:
        raise CampaignError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
    if not segment_s > 0:
        raise CampaignError(f"segment_s: {segment_s} must be > 0 s")
    clock = _Clock()
    with clock("campaign"):
        c = load(campaign)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag_path = out / (bag_name or _safe(c.name))
    if bag_path.exists():
        raise CampaignError(f"bag path: {bag_path} exists already; choose another --out or remove it")
    if frames is not None and mode != "offline":
        raise CampaignError("frames: the bus-frame hook is for offline runs; over the graph the bridge node "
                         "publishes /hil/bridge/raw")
    if mode == "ros" and c.dut.closed_loop:
        raise CampaignError(f"dut: {c.dut.name!r} over the graph: start it with `hil launch "
                            "config/launch/closed_loop.yaml` (the autopilot node in the graph); `hil run --mode ros` "
                            "records open-loop campaigns (dut: none)")
    if mode == "offline":
        bag = _run_offline(c, bag_path, storage, progress, segment_s, clock, frames)
    else:
        bag = _run_ros(c, bag_path, storage, progress, clock, domain_id=domain_id)
    return RunResult(bag_path=bag_path, mode=mode, campaign=c.name, seed=int(c.seed), sim_s=float(c.duration_s),
                     wall_s=time.perf_counter() - t_start, messages=sum(bag.counts.values()), faults=len(c.faults),
                     topics=dict(bag.counts), stages=dict(clock.stages))


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name) or "run"
