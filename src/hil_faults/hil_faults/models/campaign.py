"""Campaign files (config/campaigns/*.yaml): one pure loader into frozen dataclasses.

A campaign is one repeatable test case (FPGA paper section 5.3: trigger time, stop time, fault
components, impact factors and flight task). Top-level keys:

    name, description, seed, duration_s, physics_rate_hz, start_epoch,
    vehicle (a name in config/vehicles or an inline mapping), home {lat_deg, lon_deg, alt_m},
    wind {vel_ned_mps, gust_std_mps, gust_tau_s}, ambient {temp_offset_degc, temp_profile},
    task (the flight task: hil_dynamics' schema, passed through as a mapping),
    sensors {instance: {chip, kind, rate_hz, fidelity}}, faults [FaultCase mappings],
    base (optional: another campaign file whose keys this one overrides, key by key).

The YAML is *composed* (not just loaded) so every value keeps its node mark: an error names
``file:line`` and the field path (``faults[2].magnitude``) and the allowed values. Faults get
``fault_id`` ``f<n>-<mode>`` when they have none and, when they give no ``seed``, one derived
from the campaign seed and their index, so a campaign seed changes every random process.
"""

from __future__ import annotations

import datetime as dt
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from hil_faults.errors import FaultError
from hil_faults.models import catalog, profile
from hil_faults.models.fault import FaultCase

__all__ = [
    "CAMPAIGN_KEYS",
    "Ambient",
    "Campaign",
    "Home",
    "SensorSpec",
    "Wind",
    "campaigns_dir",
    "config_dir",
    "load_campaign",
    "parse_campaign",
    "parse_fault_source",
    "parse_faults",
]

CAMPAIGN_KEYS: tuple[str, ...] = (
    "name", "description", "seed", "duration_s", "physics_rate_hz", "start_epoch", "vehicle", "home",
    "wind", "ambient", "task", "sensors", "faults", "base")
_SENSOR_KEYS = ("chip", "kind", "rate_hz", "fidelity")
_GNSS_FIDELITIES = ("simple", "constellation")
_DEFAULT_EPOCH = "2025-06-01T12:00:00Z"
_MAX_BASE_DEPTH = 8

Path_ = tuple[str | int, ...]


@dataclass(frozen=True)
class Home:
    """Origin of the local NED frame (WGS84)."""

    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0


@dataclass(frozen=True)
class Wind:
    """Mean wind (NED, the velocity of the air) and a first-order gust process."""

    vel_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std_mps: float = 0.0
    gust_tau_s: float = 2.0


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
    wind: Wind
    ambient: Ambient
    task: Mapping[str, Any]
    sensors: Mapping[str, SensorSpec]
    faults: tuple[FaultCase, ...]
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
        raise FaultError(f"field 'fault_id': unknown fault id {fault_id!r}; allowed: "
                         f"{catalog.allowed(f.fault_id for f in self.faults)}", field="fault_id")


# ------------------------------------------------------------------ directories
def config_dir() -> Path | None:
    """The workspace's config/ (env HIL_ROOT, else the source tree above this file), or None."""
    roots = [Path(os.environ["HIL_ROOT"])] if os.environ.get("HIL_ROOT") else []
    roots += list(Path(__file__).resolve().parents)
    for r in roots:
        if (r / "config" / "campaigns").is_dir():
            return r / "config"
    return None


def campaigns_dir() -> Path:
    d = config_dir()
    if d is None:
        raise FaultError("campaign: cannot find config/campaigns (set HIL_ROOT to the workspace root)")
    return d / "campaigns"


# ------------------------------------------------------------------ YAML with marks
class YamlLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    """SafeLoader (libyaml's parser when PyYAML has it: ~10x faster, the same nodes and marks) with
    YAML 1.2 scalars: only true/false are booleans (``mode: off`` stays the string 'off') and
    ``1e-5`` is a float. Campaign files, sweep files and bag metadata are all read with it."""


_Loader = YamlLoader


_Loader.yaml_implicit_resolvers = {
    ch: [(tag, rx) for tag, rx in resolvers if tag not in ("tag:yaml.org,2002:bool", "tag:yaml.org,2002:float")]
    for ch, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
# floats as YAML 1.2 writes them: 1e-5 is a float (YAML 1.1 wants a dot); a plain 10 stays an int
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)?\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))

class _Doc:
    """Plain data of one composed YAML document and the (file, line) of every value by path."""

    def __init__(self, text: str, source: str) -> None:
        self.source = source
        self.marks: dict[Path_, tuple[str, int]] = {}
        self.bare_null: set[Path_] = set()  # scalars written as the word null (mode: null)
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            self.data = None if node is None else self._build(loader, node, ())
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line = mark.line + 1 if mark is not None else 0
            raise FaultError(f"{source}:{line}: not valid YAML: {exc.problem or exc}") from None
        finally:
            loader.dispose()

    def _build(self, loader: _Loader, node: yaml.Node, path: Path_) -> Any:
        self.marks[path] = (self.source, node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            out: dict[Any, Any] = {}
            for k_node, v_node in node.value:
                key = loader.construct_object(k_node, deep=True)
                if not isinstance(key, str | int):
                    raise FaultError(f"{self.source}:{k_node.start_mark.line + 1}: keys must be strings")
                if key in out:
                    raise FaultError(f"{self.source}:{k_node.start_mark.line + 1}: field "
                                     f"{_fmt(path + (key,))!r}: duplicate key")
                out[key] = self._build(loader, v_node, path + (key,))
            return out
        if isinstance(node, yaml.SequenceNode):
            return [self._build(loader, v, path + (i,)) for i, v in enumerate(node.value)]
        value = loader.construct_object(node, deep=True)
        if value is None and node.value in ("null", "Null", "NULL"):
            self.bare_null.add(path)
        return value


def _fmt(path: Path_) -> str:
    s = ""
    for p in path:
        s += f"[{p}]" if isinstance(p, int) else (f".{p}" if s else str(p))
    return s


class _Ctx:
    """Error helper: names file:line of the deepest known node of a path."""

    def __init__(self, marks: Mapping[Path_, tuple[str, int]], source: str) -> None:
        self.marks = marks
        self.source = source

    def where(self, path: Path_) -> str:
        p = path
        while p and p not in self.marks:
            p = p[:-1]
        src, line = self.marks.get(p, (self.source, 0))
        return f"{src}:{line}" if line else src

    def fail(self, path: Path_, msg: str) -> FaultError:
        return FaultError(f"{self.where(path)}: field {_fmt(path)!r}: {msg}", field=_fmt(path))


def _load_with_base(text: str, source: str, base_dir: Path | None, depth: int = 0
                    ) -> tuple[dict[str, Any], dict[Path_, tuple[str, int]]]:
    doc = _Doc(text, source)
    _fix_null_modes(doc)
    ctx = _Ctx(doc.marks, source)
    data = doc.data
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ctx.fail((), f"a campaign must be a mapping of {catalog.allowed(CAMPAIGN_KEYS)}")
    base = data.get("base")
    if base is None:
        return data, doc.marks
    if depth >= _MAX_BASE_DEPTH:
        raise ctx.fail(("base",), f"more than {_MAX_BASE_DEPTH} nested base files (a cycle?)")
    if not isinstance(base, str) or not base:
        raise ctx.fail(("base",), "must be a campaign file path (relative to this file)")
    bpath = Path(base)
    if not bpath.is_absolute():
        bpath = (base_dir or campaigns_dir()) / bpath
    if not bpath.is_file():
        raise ctx.fail(("base",), f"base campaign {str(bpath)!r} not found")
    bdata, bmarks = _load_with_base(bpath.read_text(), str(bpath), bpath.parent, depth + 1)
    merged = dict(bdata)
    merged.pop("name", None)
    merged.pop("description", None)
    marks = {k: v for k, v in bmarks.items() if not (k and k[0] in data)}
    for k, v in data.items():
        if k != "base":
            merged[k] = v
    marks.update({k: v for k, v in doc.marks.items()})
    return merged, marks


def _fix_null_modes(doc: _Doc) -> None:
    """``mode: null`` (unquoted) means the null fault mode, not a missing mode."""
    for path in doc.bare_null:
        if path and path[-1] == "mode":
            parent: Any = doc.data
            for p in path[:-1]:
                parent = parent[p]
            parent["mode"] = "null"


# ------------------------------------------------------------------ field readers
def _num(ctx: _Ctx, d: Mapping[str, Any], path: Path_, key: str, default: float | None, *,
         lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False) -> float:
    if key not in d or d[key] is None:
        if default is None:
            raise ctx.fail(path + (key,), "required (a number)")
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ctx.fail(path + (key,), f"must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ctx.fail(path + (key,), f"must be finite, got {v!r}")
    if v < lo or v > hi or (lo_open and v == lo):
        br = "(" if lo_open else "["
        raise ctx.fail(path + (key,), f"{v:g} out of range; allowed: {br}{lo:g}, {hi:g}]")
    return v


def _str(ctx: _Ctx, d: Mapping[str, Any], path: Path_, key: str, default: str | None,
         choices: tuple[str, ...] | None = None) -> str:
    if key not in d or d[key] is None:
        if default is None:
            raise ctx.fail(path + (key,), "required (a string)")
        return default
    v = d[key]
    if not isinstance(v, str):
        raise ctx.fail(path + (key,), f"must be a string, got {v!r}")
    if choices is not None and v not in choices:
        raise ctx.fail(path + (key,), f"unknown value {v!r}; allowed: {catalog.allowed(choices)}")
    return v


def _map(ctx: _Ctx, d: Mapping[str, Any], path: Path_, key: str, allowed: tuple[str, ...] | None
         ) -> dict[str, Any]:
    v = d.get(key)
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise ctx.fail(path + (key,), "must be a mapping")
    if allowed is not None:
        for k in v:
            if k not in allowed:
                raise ctx.fail(path + (key, k), f"unknown key {k!r}; allowed: {catalog.allowed(allowed)}")
    return v


def _parse_epoch(s: str) -> dt.datetime:
    t = dt.datetime.fromisoformat(s.replace("Z", "+00:00"))
    if t.tzinfo is None:
        t = t.replace(tzinfo=dt.UTC)
    return t


def _yaml_names(d: Path | None) -> list[str]:
    if d is None or not d.is_dir():
        return []
    return sorted(p.stem for p in d.glob("*.yaml"))


# ------------------------------------------------------------------ faults
def _faults(ctx: _Ctx, items: Any, path: Path_, seed: int, targets: Mapping[str, str] | None,
            duration_s: float | None) -> tuple[FaultCase, ...]:
    if items is None:
        return ()
    if not isinstance(items, list):
        raise ctx.fail(path, "must be a list of fault mappings")
    out: list[FaultCase] = []
    seen: dict[str, int] = {}
    for i, item in enumerate(items):
        p = path + (i,)
        try:
            f = FaultCase.from_dict(item)
        except FaultError as exc:
            raise ctx.fail(p + _field_path(exc.field), _strip(str(exc), exc.field)) from None
        if not f.fault_id:
            f = f.with_id(f"f{i + 1}-{f.mode}")
        if not isinstance(item, Mapping) or "seed" not in item:
            f = f.replace(seed=profile.stream_key(seed, "fault", i))
        try:
            f.validate(targets=targets)
        except FaultError as exc:
            raise ctx.fail(p + _field_path(exc.field), _strip(str(exc), exc.field)) from None
        if f.fault_id in seen:
            raise ctx.fail(p + ("fault_id",), f"duplicate fault id {f.fault_id!r} (also faults[{seen[f.fault_id]}])")
        if duration_s is not None and f.onset_s >= duration_s:
            raise ctx.fail(p + ("onset_s",), f"{f.onset_s:g} s is not before the campaign end "
                           f"(duration_s {duration_s:g}); allowed: [0, {duration_s:g})")
        seen[f.fault_id] = i
        out.append(f)
    return tuple(out)


def _field_path(fld: str) -> Path_:
    if not fld:
        return ()
    return tuple(fld.split("."))


def _strip(msg: str, fld: str) -> str:
    """Drop the 'fault ... field 'x': ' prefix of a FaultError message (the loader adds its own)."""
    tag = f"field '{fld}': "
    return msg.split(tag, 1)[1] if tag in msg else msg


# ------------------------------------------------------------------ campaign
def parse_campaign(text: str, *, source: str = "<text>", base_dir: Path | str | None = None,
                   seed: int | None = None) -> Campaign:
    """Parse and validate campaign YAML text; ``seed`` overrides the file's seed."""
    bdir = Path(base_dir) if base_dir is not None else None
    data, marks = _load_with_base(text, source, bdir)
    ctx = _Ctx(marks, source)
    for k in data:
        if k not in CAMPAIGN_KEYS:
            raise ctx.fail((k,), f"unknown campaign key {k!r}; allowed: {catalog.allowed(CAMPAIGN_KEYS)}")
    name = _str(ctx, data, (), "name", Path(source).stem if source != "<text>" else "campaign")
    description = _str(ctx, data, (), "description", "")
    if seed is None:
        seed_v = data.get("seed", 0)
        if isinstance(seed_v, bool) or not isinstance(seed_v, int) or not 0 <= seed_v < 2**64:
            raise ctx.fail(("seed",), f"must be an integer in 0..2^64-1, got {seed_v!r}")
        seed = seed_v
    elif not 0 <= seed < 2**64:
        raise FaultError(f"field 'seed': {seed} out of range; allowed: 0..2^64-1", field="seed")
    duration_s = _num(ctx, data, (), "duration_s", None, lo=0.0, hi=1.0e6, lo_open=True)
    physics_rate_hz = _num(ctx, data, (), "physics_rate_hz", 1000.0, lo=1.0, hi=1.0e5)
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

    h = _map(ctx, data, (), "home", ("lat_deg", "lon_deg", "alt_m"))
    home = Home(_num(ctx, h, ("home",), "lat_deg", Home.lat_deg, lo=-90.0, hi=90.0),
                _num(ctx, h, ("home",), "lon_deg", Home.lon_deg, lo=-180.0, hi=180.0),
                _num(ctx, h, ("home",), "alt_m", Home.alt_m, lo=-500.0, hi=20000.0))
    w = _map(ctx, data, (), "wind", ("vel_ned_mps", "gust_std_mps", "gust_tau_s"))
    vel = w.get("vel_ned_mps", [0.0, 0.0, 0.0])
    if (not isinstance(vel, list) or len(vel) != 3
            or not all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in vel)):
        raise ctx.fail(("wind", "vel_ned_mps"), f"must be 3 finite numbers [n, e, d] m/s, got {vel!r}")
    wind = Wind((float(vel[0]), float(vel[1]), float(vel[2])),
                _num(ctx, w, ("wind",), "gust_std_mps", 0.0, lo=0.0, hi=50.0),
                _num(ctx, w, ("wind",), "gust_tau_s", 2.0, lo=0.0, hi=1.0e4, lo_open=True))
    a = _map(ctx, data, (), "ambient", ("temp_offset_degc", "temp_profile"))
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
    ambient = Ambient(_num(ctx, a, ("ambient",), "temp_offset_degc", 0.0, lo=-100.0, hi=100.0), tuple(pts))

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
    faults = _faults(ctx, data.get("faults"), ("faults",), seed,
                     {n: s.kind for n, s in sensors.items()}, duration_s)
    if _uses_base(text):
        # the bag keeps the campaign text and replays parse it without the file around it:
        # with a base file, the text is the merged campaign, self-contained
        text = (f"# {source} resolved with its base file(s); parse this text to replay the campaign\n"
                + yaml.safe_dump({k: v for k, v in data.items() if k != "base"}, sort_keys=False))
    return Campaign(name=name, description=description, seed=seed, duration_s=duration_s,
                    physics_rate_hz=physics_rate_hz, start_epoch=epoch, vehicle=vehicle, home=home,
                    wind=wind, ambient=ambient, task=MappingProxyType(task),
                    sensors=MappingProxyType(sensors), faults=faults, source=source, text=text,
                    data=MappingProxyType({k: v for k, v in data.items() if k != "base"}))


def _uses_base(text: str) -> bool:
    doc = yaml.compose(text, Loader=_Loader)
    return isinstance(doc, yaml.MappingNode) and any(
        isinstance(k, yaml.ScalarNode) and k.value == "base" for k, _ in doc.value)


def _check_with_dynamics(ctx: _Ctx, vehicle: str | Mapping[str, Any], task: Mapping[str, Any]) -> None:
    """Validate vehicle and task with hil_dynamics' own loaders when it is importable (its schema,
    not a copy of it); errors get this file's line. Without hil_dynamics the light checks stand."""
    try:
        from hil_dynamics.errors import DynamicsError
        from hil_dynamics.models.airframe import load_airframe
        from hil_dynamics.models.tasks import compile_task
    except ImportError:
        return
    try:
        airframe = load_airframe(dict(vehicle) if isinstance(vehicle, Mapping) else vehicle)
    except DynamicsError as exc:
        raise ctx.fail(("vehicle",), str(exc)) from None
    try:
        compile_task(dict(task), airframe.kind, 10.0)
    except DynamicsError as exc:
        raise ctx.fail(("task",), f"{exc} (vehicle kind {airframe.kind})") from None


def _sensors(ctx: _Ctx, items: Any, cfg: Path | None) -> dict[str, SensorSpec]:
    if not isinstance(items, dict) or not items:
        raise ctx.fail(("sensors",), "required: a mapping of sensor instance -> {chip, rate_hz, fidelity}")
    chips = _yaml_names(cfg / "sensors" if cfg else None)
    out: dict[str, SensorSpec] = {}
    for name, spec in items.items():
        p: Path_ = ("sensors", name)
        if not isinstance(name, str) or not name:
            raise ctx.fail(p, "sensor instance names must be strings (imu0, mag0, baro0, gnss0)")
        if isinstance(spec, str):
            spec = {"chip": spec}
        if not isinstance(spec, dict):
            raise ctx.fail(p, "must be a chip name or a mapping {chip, kind, rate_hz, fidelity}")
        for k in spec:
            if k not in _SENSOR_KEYS:
                raise ctx.fail(p + (k,), f"unknown key {k!r}; allowed: {catalog.allowed(_SENSOR_KEYS)}")
        inferred = catalog.kind_of_target(name)
        kind = _str(ctx, spec, p, "kind", inferred, tuple(catalog.SENSOR_KINDS)) if (
            "kind" in spec or inferred is None) else inferred
        if inferred is not None and kind != inferred:
            raise ctx.fail(p + ("kind",), f"{kind!r} contradicts the instance name {name!r} ({inferred})")
        chip = _str(ctx, spec, p, "chip", None)
        if chips and chip not in chips and not chip.endswith(".yaml"):
            raise ctx.fail(p + ("chip",), f"unknown chip {chip!r}; allowed: {catalog.allowed(chips)}")
        rate = _num(ctx, spec, p, "rate_hz", math.nan, lo=0.0, hi=1.0e5, lo_open=True) if (
            spec.get("rate_hz") is not None) else None
        fid = None
        if "fidelity" in spec:
            if kind != "gnss":
                raise ctx.fail(p + ("fidelity",), "only GNSS sensors have a fidelity")
            fid = _str(ctx, spec, p, "fidelity", None, _GNSS_FIDELITIES)
        _check_chip(ctx, p, chip, kind)
        out[name] = SensorSpec(name, kind, chip, rate, fid)
    return out


def _check_chip(ctx: _Ctx, path: Path_, chip: str, kind: str) -> None:
    """Load the chip file with hil_sensors' loader when importable: it must exist and be of ``kind``."""
    try:
        from hil_sensors.errors import SensorError
        from hil_sensors.models.config import find_chip_file, load_sensor_config
    except ImportError:
        return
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
    p = Path(path)
    if not p.is_file():
        alt = campaigns_dir() / (str(path) if str(path).endswith(".yaml") else f"{path}.yaml")
        if not p.suffix and alt.is_file():
            p = alt
        else:
            raise FaultError(f"campaign file {str(path)!r} not found", field="path")
    try:
        text = p.read_text()
    except OSError as exc:
        raise FaultError(f"campaign file {str(p)!r}: {exc.strerror}", field="path") from None
    return parse_campaign(text, source=str(p), base_dir=p.parent, seed=seed)


def parse_faults(text: str, *, source: str = "<text>", targets: Mapping[str, str] | None = None,
                 base_dir: Path | str | None = None, seed: int = 0) -> tuple[FaultCase, ...]:
    """The faults of YAML text: a whole campaign, a mapping with only ``faults``, or a bare list.

    For the LoadCampaign service: a full campaign is validated as such (its own sensors are the
    targets); a bare fault list is checked against ``targets`` (None = names read as <kind><n>).
    """
    return parse_fault_source(text, source=source, targets=targets, base_dir=base_dir, seed=seed)[0]


def parse_fault_source(text: str, *, source: str = "<text>", targets: Mapping[str, str] | None = None,
                       base_dir: Path | str | None = None, seed: int = 0
                       ) -> tuple[tuple[FaultCase, ...], dict[str, str] | None]:
    """Like parse_faults, plus the sensor targets (instance -> kind) when the text is a full campaign."""
    doc = _Doc(text, source)
    _fix_null_modes(doc)
    data = doc.data
    ctx = _Ctx(doc.marks, source)
    if isinstance(data, list):
        return _faults(ctx, data, (), seed, targets, None), None
    if isinstance(data, dict) and set(data) <= {"faults", "seed"}:
        s = data.get("seed", seed)
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**64:
            raise ctx.fail(("seed",), f"must be an integer in 0..2^64-1, got {s!r}")
        return _faults(ctx, data.get("faults"), ("faults",), s, targets, None), None
    if isinstance(data, dict):
        c = parse_campaign(text, source=source, base_dir=base_dir)
        return c.faults, c.targets
    raise ctx.fail((), "must be a campaign mapping, a mapping with 'faults', or a list of faults")
