"""Campaign -> models: the dynamics' keyword arguments, the truth cache, the sensor models and seeds.

Random streams: the dynamics get the campaign seed; sensor ``<instance>`` gets
``numpy.random.default_rng(sensor_seed(seed, instance))`` (a SeedSequence keyed by the CRC-32 of the
instance name), the seed a sensor node is started with in ROS mode.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_campaigns.bag import CdrLayout
from hil_campaigns.campaign import Campaign, SensorSpec, load_campaign, parse_campaign
from hil_campaigns.errors import CampaignError
from hil_campaigns.runner.messages import truth_values
from hil_dynamics.models.airframe import load_airframe
from hil_dynamics.models.sim import WindModel, simulate
from hil_dynamics.models.state import TruthBatch
from hil_faults.models import catalog
from hil_faults.models.fault import FaultCase
from hil_sensors.models.baro import BaroModel
from hil_sensors.models.config import SensorConfig, find_chip_file, load_chip
from hil_sensors.models.gnss_receivers import make_gnss_receiver
from hil_sensors.models.imu import ImuModel
from hil_sensors.models.mag import MagModel

__all__ = ["TruthCache", "custom_data", "load", "safe_name", "sensor_model", "sensor_seed", "sensor_with_stream",
           "sim_kwargs", "truth_cache"]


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


def safe_name(name: str) -> str:
    """``name`` with every character but letters, digits and ``-_.`` replaced by ``_`` (a bag name)."""
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name) or "run"


def custom_data(c: Campaign, mode: str) -> dict[str, str]:
    """The bag's ``custom_data`` of a run of ``c`` in ``mode``."""
    return {"hil.campaign_name": c.name, "hil.campaign_source": str(c.source), "hil.campaign_yaml": c.text,
            "hil.seed": str(int(c.seed)), "hil.mode": mode, "hil.duration_s": repr(float(c.duration_s)),
            "hil.sensor_seeds": ",".join(f"{n}={sensor_seed(c.seed, n)}" for n in c.sensors)}


def plain(x: Any) -> Any:
    """``x`` with every Mapping a dict, every tuple a list and every numpy scalar a Python one (YAML- and
    JSON-dumpable); the campaign runner's and the sweeps' one thawing rule."""
    if isinstance(x, Mapping):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def sim_kwargs(c: Campaign) -> dict[str, Any]:
    """Keyword arguments of ``hil_dynamics.models.sim.simulate`` for campaign ``c``; an actuator fault
    (it acts through the closed loop's rotors) in an open-loop campaign is refused."""
    for i, f in enumerate(c.faults):
        if f.layer == "actuator" and not c.dut.closed_loop:
            raise CampaignError(f"field 'faults[{i}].layer': actuator faults act in the closed loop; allowed "
                                "with dut: reference (this campaign has dut: none)", field=f"faults[{i}].layer")
    wind = plain(c.data.get("wind") or {})  # the campaign's block as written: one wind schema (WindModel)
    ambient: dict[str, Any] = {}
    if c.ambient.temp_offset_degc:
        ambient["sea_level_temp_degc"] = 15.0 + c.ambient.temp_offset_degc
    if c.ambient.temp_profile:
        ambient["schedule"] = [list(p) for p in c.ambient.temp_profile]
    return {
        "vehicle": c.vehicle if isinstance(c.vehicle, str) else dict(c.vehicle),
        "task": plain(c.task),
        "duration_s": float(c.duration_s),
        "rate_hz": float(c.physics_rate_hz),
        "seed": int(c.seed),
        "home_lla": (c.home.lat_deg, c.home.lon_deg, c.home.alt_m),
        "wind": wind,
        "ambient": ambient or None,
        "start_epoch_utc": c.start_epoch,
    }


class TruthCache:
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
        self._entries: list[tuple[str, Any, TruthBatch]] = []
        self._encoded: dict[tuple[int, int, int, str, bytes], NDArray[np.uint8]] = {}
        self.hits = self.misses = 0

    @staticmethod
    def key(kw: Mapping[str, Any]) -> str:
        kk = dict(kw)
        if not any(WindModel.from_mapping(kk["wind"]).gust_std_mps):
            kk["seed"] = None
        return json.dumps(kk, sort_keys=True, default=repr)

    def simulate(self, kw: Mapping[str, Any]) -> TruthBatch:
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

    def encoded(self, truth: TruthBatch, i0: int, i1: int, layout: CdrLayout) -> NDArray[np.uint8]:
        """The ``/hil/truth`` CDR payloads of rows ``i0:i1``: encoded once per cached flight and layout
        (runs sharing a flight write the same truth messages)."""
        key = (id(truth), i0, i1, layout.msgtype, layout.template)
        hit = self._encoded.get(key)
        if hit is None:
            hit = layout.encode(truth_values(truth, i0, i1))
            if any(e[2] is truth for e in self._entries):
                hit.flags.writeable = False
                self._encoded[key] = hit
        return hit

    def clear(self) -> None:
        self._entries = []
        self._encoded = {}
        self.hits = self.misses = 0


truth_cache = TruthCache()


@functools.lru_cache(maxsize=64)
def _chip(path: str, mtime_ns: int) -> SensorConfig:
    return load_chip(path)


def _load_chip(chip: str) -> SensorConfig:
    """A chip file's config, parsed once per process and file version (runs of a sweep share it)."""
    path = find_chip_file(chip)
    return _chip(str(path), path.stat().st_mtime_ns)


def sensor_model(name: str, spec: SensorSpec, faults: Sequence[FaultCase],
                 start_epoch_utc: str | None = None) -> Any:
    """The hil_sensors model of campaign sensor ``name`` (chip file, rate and fidelity of ``spec``)."""
    cfg = _load_chip(spec.chip)
    changes: dict[str, Any] = {}
    if spec.rate_hz:
        changes["rate_hz"] = float(spec.rate_hz)
    if spec.kind == "gnss" and spec.fidelity:
        changes["fidelity"] = spec.fidelity
    if changes:
        cfg = dataclasses.replace(cfg, **changes)
    if spec.kind == "imu":
        return ImuModel(cfg, name, faults)
    if spec.kind == "mag":
        return MagModel(cfg, name, faults)
    if spec.kind == "baro":
        return BaroModel(cfg, name, faults)
    if spec.kind == "gnss":
        return make_gnss_receiver(cfg, name, faults, start_epoch_utc=start_epoch_utc)
    raise CampaignError(f"sensors.{name}.kind: {spec.kind!r}; allowed: {catalog.allowed(catalog.SENSOR_KINDS)}")


def sensor_with_stream(name: str, spec: SensorSpec, faults: Sequence[FaultCase], seed: int,
                       start_epoch_utc: str | None = None) -> tuple[Any, np.random.Generator]:
    """Sensor ``name``'s model and its generator (seed ``sensor_seed``) for a run: every pass of a run
    (recording, closed loop) builds its sensors here, so they draw the same numbers."""
    return sensor_model(name, spec, faults, start_epoch_utc), np.random.default_rng(sensor_seed(seed, name))
