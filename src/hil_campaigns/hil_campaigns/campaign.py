"""Campaign files (config/campaigns/*.yaml): one pure loader into frozen dataclasses.

A campaign is one repeatable test case (FPGA paper section 5.3: trigger time, stop time, fault
components, impact factors and flight task). Top-level keys:

    name, description, seed, duration_s, physics_rate_hz, start_epoch,
    vehicle (a name in config/vehicles or an inline mapping), home {lat_deg, lon_deg, alt_m},
    wind (hil_dynamics' WindModel schema: vel_ned_mps | speed_mps + from_deg, gust_std_mps, gust_tau_s),
    ambient {temp_offset_degc, temp_profile},
    task (the flight task: hil_dynamics' schema, passed through as a mapping),
    sensors {instance: {chip, kind, rate_hz, fidelity}}, faults [FaultCase mappings],
    dut (who flies: reference | none | {name, path, params, status_rate_hz, twin}; hil_campaigns.dut_spec),
    record (what the bag holds: {profile: full | dataset, truth_rate_hz, compression}; hil_campaigns.record_spec),
    base (optional: another campaign file whose keys this one overrides, key by key).

The YAML is *composed* (not just loaded) so every value keeps its node mark: an error names
``file:line`` and the field path (``faults[2].magnitude``) and the allowed values. Faults get
``fault_id`` ``f<n>-<mode>`` when they have none and, when they give no ``seed``, one derived
from the campaign seed and their index, so a campaign seed changes every random process.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from hil_campaigns.dut_spec import DutSpec, default_dut
from hil_campaigns.errors import CampaignError
from hil_campaigns.record_spec import RecordSpec
from hil_common.config import Ctx, FieldPath, Fields, YamlLoader, config_dir, load_with_base
from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.airframe import load_airframe
from hil_dynamics.models.sim import WindModel
from hil_dynamics.models.tasks import compile_task
from hil_faults.models import catalog
from hil_faults.models.fault import FaultCase
from hil_faults.models.faultlist import (
    campaigns_dir,
    fault_items,
    fix_null_modes,
    read_campaign_file,
    sensor_kind,
)
from hil_sensors.errors import SensorError
from hil_sensors.models.config import find_chip_file, load_sensor_config

__all__ = [
    "CAMPAIGN_KEYS",
    "Ambient",
    "Campaign",
    "Home",
    "SensorSpec",
    "YamlLoader",
    "campaigns_dir",
    "config_dir",
    "load_campaign",
    "parse_campaign",
]

CAMPAIGN_KEYS: tuple[str, ...] = (
    "name", "description", "seed", "duration_s", "physics_rate_hz", "start_epoch", "vehicle", "home",
    "wind", "ambient", "task", "sensors", "faults", "dut", "record", "base")
_SENSOR_KEYS = ("chip", "kind", "rate_hz", "fidelity")
_GNSS_FIDELITIES = ("simple", "constellation")
_DEFAULT_EPOCH = "2025-06-01T12:00:00Z"


@dataclass(frozen=True)
class Home:
    """Origin of the local NED frame (WGS84)."""

    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0


@dataclass(frozen=True)
class Ambient:
    """Ambient temperature: ISA deviation, and an optional profile of (t_s, temp_degc) points."""

    temp_offset_degc: float = 0.0
    temp_profile: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class SensorSpec:
    """One sensor instance: its kind, chip file (name in config/sensors or a path), rate, fidelity."""

    name: str
    kind: str
    chip: str
    rate_hz: float | None = None
    fidelity: str | None = None


@dataclass(frozen=True)
class Campaign:
    """A loaded, validated campaign."""

    name: str
    description: str
    seed: int
    duration_s: float
    physics_rate_hz: float
    start_epoch: str  # ISO 8601 UTC
    vehicle: str | Mapping[str, Any]
    home: Home
    wind: WindModel
    ambient: Ambient
    task: Mapping[str, Any]
    sensors: Mapping[str, SensorSpec]
    faults: tuple[FaultCase, ...]
    dut: DutSpec = field(default_factory=DutSpec)  # who flies: the reference autopilot, or none (open loop)
    record: RecordSpec = field(default_factory=RecordSpec)  # what the bag holds (profile, truth rate, compression)
    source: str = "<text>"  # the file path, or "<text>"
    text: str = ""  # the YAML text (the merged campaign when a base file was used), for bag metadata
    data: Mapping[str, Any] = field(default_factory=dict)  # the merged plain mapping

    @property
    def targets(self) -> dict[str, str]:
        """Sensor instance -> kind."""
        return {n: s.kind for n, s in self.sensors.items()}

    @property
    def start_epoch_unix_s(self) -> float:
        """start_epoch as seconds since 1970-01-01 UTC."""
        return _parse_epoch(self.start_epoch).timestamp()

    def fault(self, fault_id: str) -> FaultCase:
        for f in self.faults:
            if f.fault_id == fault_id:
                return f
        raise CampaignError(f"field 'fault_id': unknown fault id {fault_id!r}; allowed: "
                         f"{catalog.allowed(f.fault_id for f in self.faults)}", field="fault_id")


def _parse_epoch(s: str) -> dt.datetime:
    t = dt.datetime.fromisoformat(s.replace("Z", "+00:00"))
    if t.tzinfo is None:
        t = t.replace(tzinfo=dt.UTC)
    return t


def _yaml_names(d: Path | None) -> list[str]:
    if d is None or not d.is_dir():
        return []
    return sorted(p.stem for p in d.glob("*.yaml"))


def parse_campaign(text: str, *, source: str = "<text>", base_dir: Path | str | None = None,
                   seed: int | None = None) -> Campaign:
    """Parse and validate campaign YAML text; ``seed`` overrides the file's seed."""
    bdir = Path(base_dir) if base_dir is not None else None
    data, marks, _ = load_with_base(text, source, bdir, default_dir=campaigns_dir(), error=CampaignError,
                                    top_keys=CAMPAIGN_KEYS, on_doc=fix_null_modes)
    ctx = Ctx(marks, source, CampaignError)
    top = Fields(ctx, data)
    for k in data:
        if k not in CAMPAIGN_KEYS:
            raise ctx.fail((k,), f"unknown campaign key {k!r}; allowed: {catalog.allowed(CAMPAIGN_KEYS)}")
    name = top.str("name", Path(source).stem if source != "<text>" else "campaign")
    description = top.str("description", "")
    if seed is None:
        seed_v = data.get("seed", 0)
        if isinstance(seed_v, bool) or not isinstance(seed_v, int) or not 0 <= seed_v < 2**64:
            raise ctx.fail(("seed",), f"must be an integer in 0..2^64-1, got {seed_v!r}")
        seed = seed_v
    elif not 0 <= seed < 2**64:
        raise CampaignError(f"field 'seed': {seed} out of range; allowed: 0..2^64-1", field="seed")
    duration_s = top.num("duration_s", None, lo=0.0, hi=1.0e6, lo_open=True)
    physics_rate_hz = top.num("physics_rate_hz", 1000.0, lo=1.0, hi=1.0e5)
    epoch = data.get("start_epoch", _DEFAULT_EPOCH)
    if isinstance(epoch, dt.datetime | dt.date):
        epoch = epoch.isoformat()
    if not isinstance(epoch, str):
        raise ctx.fail(("start_epoch",), f"must be an ISO 8601 UTC time, got {epoch!r}")
    try:
        _parse_epoch(epoch)
    except ValueError:
        raise ctx.fail(("start_epoch",), f"not an ISO 8601 time: {epoch!r} (e.g. {_DEFAULT_EPOCH})") from None

    cfg = config_dir()
    vehicle = data.get("vehicle")
    if vehicle is None:
        raise ctx.fail(("vehicle",), "required: a vehicle name in config/vehicles or an inline mapping")
    if isinstance(vehicle, str):
        names = _yaml_names(cfg / "vehicles" if cfg else None)
        if names and vehicle not in names and not vehicle.endswith(".yaml"):
            raise ctx.fail(("vehicle",), f"unknown vehicle {vehicle!r}; allowed: {catalog.allowed(names)}")
    elif isinstance(vehicle, dict):
        vehicle = MappingProxyType(vehicle)
    else:
        raise ctx.fail(("vehicle",), "must be a vehicle name or a mapping")

    h = top.map("home", ("lat_deg", "lon_deg", "alt_m"))
    home = Home(Fields(ctx, h, ("home",)).num("lat_deg", Home.lat_deg, lo=-90.0, hi=90.0),
                Fields(ctx, h, ("home",)).num("lon_deg", Home.lon_deg, lo=-180.0, hi=180.0),
                Fields(ctx, h, ("home",)).num("alt_m", Home.alt_m, lo=-500.0, hi=20000.0))
    try:  # the dynamics' wind schema is the one schema (hil_dynamics.models.sim.WindModel)
        wind = WindModel.from_mapping(top.map("wind"))
    except DynamicsError as exc:
        raise ctx.fail(("wind",), str(exc).removeprefix("wind: ")) from None
    a = top.map("ambient", ("temp_offset_degc", "temp_profile"))
    prof = a.get("temp_profile") or []
    pts: list[tuple[float, float]] = []
    if not isinstance(prof, list):
        raise ctx.fail(("ambient", "temp_profile"), "must be a list of [t_s, temp_degc] pairs")
    for i, pt in enumerate(prof):
        if (not isinstance(pt, list) or len(pt) != 2
                or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in pt)):
            raise ctx.fail(("ambient", "temp_profile", i), f"must be [t_s, temp_degc], got {pt!r}")
        if pts and pt[0] <= pts[-1][0]:
            raise ctx.fail(("ambient", "temp_profile", i), "times must increase")
        pts.append((float(pt[0]), float(pt[1])))
    ambient = Ambient(Fields(ctx, a, ("ambient",)).num("temp_offset_degc", 0.0, lo=-100.0, hi=100.0), tuple(pts))

    task = data.get("task")
    if task is None:
        raise ctx.fail(("task",), "required: the flight task mapping (hil_dynamics schema)")
    if not isinstance(task, dict):
        raise ctx.fail(("task",), "must be a mapping (the flight task of hil_dynamics)")
    if not isinstance(task.get("type"), str):
        raise ctx.fail(("task", "type"), "required: the task type (hover, climb, cruise, circle, waypoints, "
                       "mission, ...; see src/hil_dynamics/README.md)")

    _check_with_dynamics(ctx, vehicle, task)
    sensors = _sensors(ctx, data.get("sensors"), cfg)
    faults = fault_items(ctx, data.get("faults"), ("faults",), seed,
                     {n: s.kind for n, s in sensors.items()}, duration_s)
    if _uses_base(text):
        # the bag keeps the campaign text and replays parse it without the file around it:
        # with a base file, the text is the merged campaign, self-contained
        text = (f"# {source} resolved with its base file(s); parse this text to replay the campaign\n"
                + yaml.safe_dump({k: v for k, v in data.items() if k != "base"}, sort_keys=False))
    if "dut" in data:
        dut = DutSpec.from_mapping(data["dut"], ctx, vehicle)
    else:
        dut = default_dut(vehicle)
    record = RecordSpec.from_mapping(data.get("record"), ctx, physics_rate_hz)
    return Campaign(name=name, description=description, seed=seed, duration_s=duration_s,
                    physics_rate_hz=physics_rate_hz, start_epoch=epoch, vehicle=vehicle, home=home,
                    wind=wind, ambient=ambient, task=MappingProxyType(task),
                    sensors=MappingProxyType(sensors), faults=faults, dut=dut, record=record, source=source, text=text,
                    data=MappingProxyType({k: v for k, v in data.items() if k != "base"}))


def _uses_base(text: str) -> bool:
    doc = yaml.compose(text, Loader=YamlLoader)
    return isinstance(doc, yaml.MappingNode) and any(
        isinstance(k, yaml.ScalarNode) and k.value == "base" for k, _ in doc.value)


def _check_with_dynamics(ctx: Ctx, vehicle: str | Mapping[str, Any], task: Mapping[str, Any]) -> None:
    """Validate vehicle and task with hil_dynamics' own loaders (its schema, not a copy of it);
    errors get this file's line."""
    try:
        airframe = load_airframe(dict(vehicle) if isinstance(vehicle, Mapping) else vehicle)
    except DynamicsError as exc:
        raise ctx.fail(("vehicle",), str(exc)) from None
    try:
        compile_task(dict(task), airframe.kind, 10.0)
    except DynamicsError as exc:
        raise ctx.fail(("task",), f"{exc} (vehicle kind {airframe.kind})") from None


def _sensors(ctx: Ctx, items: Any, cfg: Path | None) -> dict[str, SensorSpec]:
    if not isinstance(items, dict) or not items:
        raise ctx.fail(("sensors",), "required: a mapping of sensor instance -> {chip, rate_hz, fidelity}")
    chips = _yaml_names(cfg / "sensors" if cfg else None)
    out: dict[str, SensorSpec] = {}
    for name, spec in items.items():
        p: FieldPath = ("sensors", name)
        if not isinstance(name, str) or not name:
            raise ctx.fail(p, "sensor instance names must be strings (imu0, mag0, baro0, gnss0)")
        if isinstance(spec, str):
            spec = {"chip": spec}
        if not isinstance(spec, dict):
            raise ctx.fail(p, "must be a chip name or a mapping {chip, kind, rate_hz, fidelity}")
        for k in spec:
            if k not in _SENSOR_KEYS:
                raise ctx.fail(p + (k,), f"unknown key {k!r}; allowed: {catalog.allowed(_SENSOR_KEYS)}")
        kind = sensor_kind(ctx, name, spec)
        chip = Fields(ctx, spec, p).str("chip", None)
        if chips and chip not in chips and not chip.endswith(".yaml"):
            raise ctx.fail(p + ("chip",), f"unknown chip {chip!r}; allowed: {catalog.allowed(chips)}")
        rate = Fields(ctx, spec, p).num("rate_hz", math.nan, lo=0.0, hi=1.0e5, lo_open=True) if (
            spec.get("rate_hz") is not None) else None
        fid = None
        if "fidelity" in spec:
            if kind != "gnss":
                raise ctx.fail(p + ("fidelity",), "only GNSS sensors have a fidelity")
            fid = Fields(ctx, spec, p).str("fidelity", None, _GNSS_FIDELITIES)
        _check_chip(ctx, p, chip, kind)
        out[name] = SensorSpec(name, kind, chip, rate, fid)
    return out


def _check_chip(ctx: Ctx, path: FieldPath, chip: str, kind: str) -> None:
    """Load the chip file with hil_sensors' loader: it must exist and be of ``kind``."""
    try:
        file = find_chip_file(chip)
        key = (str(file.resolve()), file.stat().st_mtime_ns)
        if key not in _CHIP_KINDS:
            _CHIP_KINDS[key] = str(getattr(load_sensor_config(file), "kind", kind))
    except SensorError as exc:
        raise ctx.fail(path + ("chip",), str(exc)) from None
    if _CHIP_KINDS[key] != kind:
        raise ctx.fail(path + ("chip",), f"chip {chip!r} is a {_CHIP_KINDS[key]} sensor, not {kind}")


_CHIP_KINDS: dict[tuple[str, int], str] = {}  # (chip file, mtime) -> kind: a chip file is read once


def load_campaign(path: str | Path, *, seed: int | None = None) -> Campaign:
    """Load a campaign file: a path, or a name in config/campaigns (``default``, ``modes/imu0_bias``)."""
    p, text = read_campaign_file(path, CampaignError)
    return parse_campaign(text, source=str(p), base_dir=p.parent, seed=seed)
