"""Flight tasks (the ground station's automatic test tasks) -> a leg table the built-in controller flies.

A task is a mapping (YAML in campaign files), ``type`` one of ``TASK_TYPES``; every type is a short
form of a ``mission``: a list of legs (hold, goto, orbit, takeoff, land) compiled into the
``LEGS`` array of ``hil_dynamics.models.core``. Altitudes are heights above home in metres (up
positive); horizontal positions are ``[north, east]`` metres from home. The schema, the defaults
per vehicle kind and examples are in the package README. ``compile_task`` also returns the start
condition (position, heading, speed, on ground) the simulator initialises the vehicle with.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models import core as C

__all__ = ["LEG_TYPES", "TASK_TYPES", "CompiledTask", "StartCondition", "compile_task", "parse_task"]

TASK_TYPES = ("hover", "climb", "descend", "cruise", "circle", "waypoints", "takeoff", "land", "mission")
LEG_TYPES = ("hold", "goto", "orbit", "takeoff", "land")
_LEG_ID = {"hold": C.LEG_HOLD, "goto": C.LEG_GOTO, "orbit": C.LEG_ORBIT, "takeoff": C.LEG_TAKEOFF,
           "land": C.LEG_LAND}

# which task and leg types each vehicle kind can fly
_TASKS_BY_KIND = {
    "multirotor": TASK_TYPES,
    "fixed_wing": ("hover", "climb", "descend", "cruise", "circle", "waypoints", "mission"),
    "rover": ("cruise", "circle", "waypoints", "mission"),
    "boat": ("cruise", "circle", "waypoints", "mission"),
}
_LEGS_BY_KIND = {
    "multirotor": LEG_TYPES,
    "fixed_wing": ("hold", "goto", "orbit"),
    "rover": ("hold", "goto", "orbit"),
    "boat": ("hold", "goto", "orbit"),
}
_DEFAULT_ALT_M = {"multirotor": 10.0, "fixed_wing": 100.0, "rover": 0.0, "boat": 0.0}
_DEFAULT_ACCEPT_M = {"multirotor": 0.5, "fixed_wing": 30.0, "rover": 1.5, "boat": 3.0}
_DEFAULT_ACCEL = {"multirotor": 2.0, "fixed_wing": 2.0, "rover": 1.0, "boat": 0.5}
_FAR_M = 1.0e6  # "cruise" flies towards a point this far away

_COMMON = ("type", "start")
_KEYS = {
    "hover": ("alt_m", "position_ne_m", "yaw_deg", "duration_s"),
    "climb": ("alt_m", "target_alt_m", "rate_mps", "heading_deg", "speed_mps"),
    "descend": ("alt_m", "target_alt_m", "rate_mps", "heading_deg", "speed_mps"),
    "cruise": ("alt_m", "heading_deg", "speed_mps"),
    "circle": ("alt_m", "radius_m", "speed_mps", "direction", "center_ne_m", "duration_s"),
    "waypoints": ("alt_m", "waypoints", "speed_mps", "acceptance_radius_m", "yaw_deg"),
    "takeoff": ("alt_m", "rate_mps", "yaw_deg"),
    "land": ("alt_m", "rate_mps", "yaw_deg"),
    "mission": ("legs",),
}
_START_KEYS = ("pos_ned_m", "alt_m", "yaw_deg", "speed_mps", "on_ground")
_LEG_KEYS = ("leg", "position_ne_m", "alt_m", "speed_mps", "rate_mps", "duration_s", "radius_m",
             "direction", "yaw_deg", "acceptance_radius_m", "accel_mps2")


@dataclass(frozen=True)
class StartCondition:
    """Initial state of a task: NED position [m], heading [rad], forward speed [m/s], resting on ground."""

    pos_ned_m: tuple[float, float, float]
    yaw_rad: float
    speed_mps: float
    on_ground: bool


@dataclass(frozen=True, eq=False)
class CompiledTask:
    """The leg table (``core.L_*`` columns) and the start condition."""

    legs: NDArray[np.float64]
    start: StartCondition
    task: Mapping[str, Any]


def parse_task(task: str | Mapping[str, Any]) -> dict[str, Any]:
    """A task mapping from a mapping or a YAML string (a file path is read by the caller)."""
    if isinstance(task, str):
        try:
            data = yaml.safe_load(task)
        except yaml.YAMLError as exc:
            raise DynamicsError(f"task: not valid YAML: {exc}") from None
    else:
        data = task
    if not isinstance(data, Mapping):
        raise DynamicsError(f"task: must be a mapping with a 'type' (one of {list(TASK_TYPES)})")
    return dict(data)


class _T:
    """Typed access to one task or leg mapping; messages name the key and the allowed values."""

    def __init__(self, d: Mapping[str, Any], where: str, allowed: Sequence[str]) -> None:
        unknown = [k for k in d if k not in allowed]
        if unknown:
            raise DynamicsError(f"{where}: unknown keys {unknown}; allowed {sorted(allowed)}")
        self.d = d
        self.where = where

    def num(self, key: str, default: float | None, lo: float = -math.inf, hi: float = math.inf,
            strict_lo: bool = False) -> float:
        if key not in self.d or self.d[key] is None:
            if default is None:
                raise DynamicsError(f"{self.where}.{key}: required (a number in [{lo}, {hi}])")
            return float(default)
        v = self.d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DynamicsError(f"{self.where}.{key}: {v!r} is not a finite number")
        v = float(v)
        if v < lo or v > hi or (strict_lo and v == lo):
            raise DynamicsError(f"{self.where}.{key}: {v} outside {'(' if strict_lo else '['}{lo}, {hi}]")
        return v

    def vec(self, key: str, n: int, default: Sequence[float] | None) -> list[float]:
        if key not in self.d:
            if default is None:
                raise DynamicsError(f"{self.where}.{key}: required (a list of {n} numbers)")
            return list(default)
        v = self.d[key]
        if (not isinstance(v, Sequence) or isinstance(v, str) or len(v) != n
                or not all(isinstance(e, (int, float)) and not isinstance(e, bool) and math.isfinite(e) for e in v)):
            raise DynamicsError(f"{self.where}.{key}: must be a list of {n} finite numbers, got {v!r}")
        return [float(e) for e in v]

    def choice(self, key: str, default: str, choices: Sequence[str]) -> str:
        v = self.d.get(key, default)
        if v not in choices:
            raise DynamicsError(f"{self.where}.{key}: {v!r} not allowed; allowed {list(choices)}")
        return str(v)


def _leg(typ: str, *, pos: Sequence[float] = (math.nan, math.nan, math.nan), speed: float = 0.0,
         duration: float = -1.0, radius: float = 0.0, yaw: float = math.nan, direction: float = 1.0,
         accel: float = 1.0, vz: float = 0.0) -> NDArray[np.float64]:
    row = np.zeros(C.L_N)
    row[C.L_TYPE] = _LEG_ID[typ]
    row[C.L_X : C.L_X + 3] = pos
    row[C.L_SPEED] = speed
    row[C.L_DURATION] = duration
    row[C.L_RADIUS] = radius
    row[C.L_YAW] = yaw
    row[C.L_DIR] = direction
    row[C.L_ACCEL] = accel
    row[C.L_VZ] = vz
    return row


def compile_task(task: str | Mapping[str, Any], kind: str, cruise_speed_mps: float) -> CompiledTask:
    """Validate ``task`` for a vehicle of ``kind`` and compile it to legs and a start condition."""
    d = parse_task(task)
    typ = d.get("type")
    if typ not in TASK_TYPES:
        raise DynamicsError(f"task.type: {typ!r} unknown; allowed {list(TASK_TYPES)}")
    if typ not in _TASKS_BY_KIND[kind]:
        raise DynamicsError(f"task.type: a {kind} cannot fly {typ!r}; allowed {list(_TASKS_BY_KIND[kind])}")
    r = _T(d, f"task({typ})", _COMMON + _KEYS[typ])
    surface = kind in ("rover", "boat")
    alt_default = _DEFAULT_ALT_M[kind]
    alt = 0.0 if surface else r.num("alt_m", alt_default, lo=-100.0, hi=20000.0)
    accel = _DEFAULT_ACCEL[kind]
    accept = _DEFAULT_ACCEPT_M[kind]
    speed_default = cruise_speed_mps if kind != "multirotor" else 3.0
    legs: list[NDArray[np.float64]] = []
    yaw0 = 0.0
    speed0 = cruise_speed_mps if kind == "fixed_wing" else 0.0
    on_ground = surface
    start_ne = (0.0, 0.0)
    if typ == "hover":
        ne = r.vec("position_ne_m", 2, (0.0, 0.0))
        yaw0 = math.radians(r.num("yaw_deg", 0.0, -360.0, 360.0))
        dur = r.num("duration_s", -1.0, lo=-1.0)
        start_ne = (ne[0], ne[1])
        legs.append(_leg("hold", pos=(ne[0], ne[1], -alt), duration=dur, yaw=yaw0 if kind == "multirotor"
                         else math.nan, accel=accel))
    elif typ in ("climb", "descend"):
        tgt = r.num("target_alt_m", None, lo=-100.0, hi=20000.0)
        if (typ == "climb") != (tgt > alt):
            raise DynamicsError(f"task({typ}).target_alt_m: {tgt} must be {'above' if typ == 'climb' else 'below'}"
                                f" alt_m {alt}")
        rate = r.num("rate_mps", 1.0, lo=0.0, hi=20.0, strict_lo=True)
        yaw0 = math.radians(r.num("heading_deg", 0.0, -360.0, 360.0))
        if kind == "multirotor":
            legs.append(_leg("hold", pos=(0.0, 0.0, -alt), duration=1.0, yaw=yaw0, accel=accel))
            legs.append(_leg("goto", pos=(0.0, 0.0, -tgt), speed=rate, radius=accept, yaw=yaw0, accel=accel))
            legs.append(_leg("hold", pos=(0.0, 0.0, -tgt), yaw=yaw0, accel=accel))
        else:
            spd = r.num("speed_mps", cruise_speed_mps, lo=0.0, hi=200.0, strict_lo=True)
            far = (_FAR_M * math.cos(yaw0), _FAR_M * math.sin(yaw0), -tgt)
            legs.append(_leg("goto", pos=far, speed=spd, radius=accept, accel=accel, vz=rate))
    elif typ == "cruise":
        yaw0 = math.radians(r.num("heading_deg", 0.0, -360.0, 360.0))
        spd = r.num("speed_mps", speed_default, lo=0.0, hi=200.0, strict_lo=True)
        far = (_FAR_M * math.cos(yaw0), _FAR_M * math.sin(yaw0), -alt)
        legs.append(_leg("goto", pos=far, speed=spd, radius=accept, yaw=yaw0 if kind == "multirotor"
                         else math.nan, accel=accel))
        if kind == "multirotor":
            speed0 = 0.0
    elif typ == "circle":
        rad = r.num("radius_m", None, lo=0.0, hi=1e5, strict_lo=True)
        spd = r.num("speed_mps", speed_default, lo=0.0, hi=200.0, strict_lo=True)
        direction = r.choice("direction", "cw", ("cw", "ccw"))
        lam = 1.0 if direction == "cw" else -1.0
        dur = r.num("duration_s", -1.0, lo=-1.0)
        # default centre: to the right (cw) or left (ccw) of the start, so the start heading (north) is tangent
        cen = r.vec("center_ne_m", 2, (0.0, lam * rad))
        legs.append(_leg("orbit", pos=(cen[0], cen[1], -alt), speed=spd, duration=dur, radius=rad,
                         direction=lam, accel=accel))
        if kind == "multirotor":
            # start on the circle, nearest the origin
            dn, de = -cen[0], -cen[1]
            dist = math.hypot(dn, de)
            ang = math.atan2(de, dn) if dist > 0 else 0.0
            start_ne = (cen[0] + rad * math.cos(ang), cen[1] + rad * math.sin(ang))
    elif typ == "waypoints":
        wps = d.get("waypoints")
        if not isinstance(wps, list) or not wps:
            raise DynamicsError("task(waypoints).waypoints: required, a list of [north_m, east_m] or "
                                "[north_m, east_m, alt_m]")
        spd = r.num("speed_mps", speed_default, lo=0.0, hi=200.0, strict_lo=True)
        accept = r.num("acceptance_radius_m", accept, lo=0.0, hi=1e4, strict_lo=True)
        yaw_wp = r.num("yaw_deg", math.nan) if "yaw_deg" in d else math.nan
        if not math.isnan(yaw_wp):
            yaw_wp = math.radians(yaw_wp)
            yaw0 = yaw_wp
        for i, wp in enumerate(wps):
            if (not isinstance(wp, Sequence) or isinstance(wp, str) or len(wp) not in (2, 3)
                    or not all(isinstance(e, (int, float)) and not isinstance(e, bool) for e in wp)):
                raise DynamicsError(f"task(waypoints).waypoints[{i}]: must be [north_m, east_m] or "
                                    f"[north_m, east_m, alt_m], got {wp!r}")
            wa = alt if len(wp) == 2 or surface else float(wp[2])
            legs.append(_leg("goto", pos=(float(wp[0]), float(wp[1]), -wa), speed=spd, radius=accept,
                             yaw=yaw_wp, accel=accel, vz=1.5 if kind == "fixed_wing" else 0.0))
        last = legs[-1][C.L_X : C.L_X + 3]
        legs.append(_leg("hold", pos=tuple(last), yaw=yaw_wp, accel=accel))
        if kind == "fixed_wing":
            w0 = wps[0]
            yaw0 = math.atan2(float(w0[1]), float(w0[0])) if math.hypot(w0[0], w0[1]) > 1 else 0.0
    elif typ == "takeoff":
        rate = r.num("rate_mps", 1.0, lo=0.0, hi=10.0, strict_lo=True)
        yaw0 = math.radians(r.num("yaw_deg", 0.0, -360.0, 360.0))
        on_ground = True
        legs.append(_leg("hold", duration=0.5, yaw=yaw0, accel=accel))
        legs.append(_leg("takeoff", pos=(math.nan, math.nan, -alt), speed=rate, yaw=yaw0, accel=accel))
        legs.append(_leg("hold", pos=(0.0, 0.0, -alt), yaw=yaw0, accel=accel))
    elif typ == "land":
        rate = r.num("rate_mps", 0.7, lo=0.0, hi=5.0, strict_lo=True)
        yaw0 = math.radians(r.num("yaw_deg", 0.0, -360.0, 360.0))
        legs.append(_leg("hold", pos=(0.0, 0.0, -alt), duration=1.0, yaw=yaw0, accel=accel))
        legs.append(_leg("land", speed=rate, yaw=yaw0, accel=1.0))
    elif typ == "mission":
        items = d.get("legs")
        if not isinstance(items, list) or not items:
            raise DynamicsError(f"task(mission).legs: required, a non-empty list of legs ({list(LEG_TYPES)})")
        cur_alt = alt_default if not surface else 0.0
        cur_ne: tuple[float, float] = (math.nan, math.nan)
        for i, it in enumerate(items):
            if not isinstance(it, Mapping):
                raise DynamicsError(f"task(mission).legs[{i}]: must be a mapping with 'leg'")
            lt = it.get("leg")
            if lt not in LEG_TYPES:
                raise DynamicsError(f"task(mission).legs[{i}].leg: {lt!r} unknown; allowed {list(LEG_TYPES)}")
            if lt not in _LEGS_BY_KIND[kind]:
                raise DynamicsError(f"task(mission).legs[{i}].leg: a {kind} cannot fly {lt!r}; "
                                    f"allowed {list(_LEGS_BY_KIND[kind])}")
            lr = _T(it, f"task(mission).legs[{i}]", _LEG_KEYS)
            la = 0.0 if surface else lr.num("alt_m", cur_alt, lo=-100.0, hi=20000.0)
            ne = lr.vec("position_ne_m", 2, (math.nan, math.nan))
            yaw = math.radians(lr.num("yaw_deg", 0.0)) if "yaw_deg" in it else math.nan
            acc_l = lr.num("accel_mps2", accel, lo=0.0, hi=50.0, strict_lo=True)
            if i == 0:
                on_ground = surface or lt == "takeoff"
                if not math.isnan(yaw):
                    yaw0 = yaw
                if lt != "takeoff" and not surface:
                    alt = la
                if not math.isnan(ne[0]) and lt in ("hold",):
                    start_ne = (ne[0], ne[1])
            if math.isnan(ne[0]) and lt in ("takeoff", "land"):
                ne = list(cur_ne)  # vertical legs keep the last horizontal target
            if lt == "hold":
                legs.append(_leg("hold", pos=(ne[0], ne[1], -la), duration=lr.num("duration_s", -1.0, lo=-1.0),
                                 yaw=yaw, accel=acc_l))
            elif lt == "goto":
                if math.isnan(ne[0]):
                    raise DynamicsError(f"task(mission).legs[{i}].position_ne_m: required for a goto leg")
                legs.append(_leg("goto", pos=(ne[0], ne[1], -la),
                                 speed=lr.num("speed_mps", speed_default, lo=0.0, hi=200.0, strict_lo=True),
                                 radius=lr.num("acceptance_radius_m", accept, lo=0.0, hi=1e4, strict_lo=True),
                                 yaw=yaw, accel=acc_l, vz=1.5 if kind == "fixed_wing" else 0.0))
            elif lt == "orbit":
                if math.isnan(ne[0]):
                    raise DynamicsError(f"task(mission).legs[{i}].position_ne_m: required (the orbit centre)")
                lam = 1.0 if lr.choice("direction", "cw", ("cw", "ccw")) == "cw" else -1.0
                legs.append(_leg("orbit", pos=(ne[0], ne[1], -la),
                                 speed=lr.num("speed_mps", speed_default, lo=0.0, hi=200.0, strict_lo=True),
                                 duration=lr.num("duration_s", -1.0, lo=-1.0),
                                 radius=lr.num("radius_m", None, lo=0.0, hi=1e5, strict_lo=True),
                                 direction=lam, yaw=yaw, accel=acc_l))
            elif lt == "takeoff":
                legs.append(_leg("takeoff", pos=(ne[0], ne[1], -la),
                                 speed=lr.num("rate_mps", 1.0, lo=0.0, hi=10.0, strict_lo=True), yaw=yaw,
                                 accel=acc_l))
            elif lt == "land":
                legs.append(_leg("land", pos=(ne[0], ne[1], math.nan),
                                 speed=lr.num("rate_mps", 0.7, lo=0.0, hi=5.0, strict_lo=True), yaw=yaw, accel=1.0))
            cur_alt = la
            if lt in ("hold", "goto") and not math.isnan(ne[0]):
                cur_ne = (ne[0], ne[1])
        if kind == "fixed_wing" and items:
            first = items[0]
            ne0 = first.get("position_ne_m")
            if isinstance(ne0, Sequence) and len(ne0) == 2 and math.hypot(ne0[0], ne0[1]) > 1:
                yaw0 = math.atan2(float(ne0[1]), float(ne0[0]))
    start = _start(d.get("start"), kind, (start_ne[0], start_ne[1], 0.0 if on_ground else -alt), yaw0, speed0,
                   on_ground)
    return CompiledTask(legs=np.array(legs, dtype=float), start=start, task=d)


def _start(spec: Any, kind: str, pos: tuple[float, float, float], yaw: float, speed: float,
           on_ground: bool) -> StartCondition:
    if spec is None:
        return StartCondition(pos, yaw, speed, on_ground)
    if not isinstance(spec, Mapping):
        raise DynamicsError("task.start: must be a mapping")
    r = _T(spec, "task.start", _START_KEYS)
    p = r.vec("pos_ned_m", 3, pos)
    if "alt_m" in spec:
        p[2] = -r.num("alt_m", None, lo=-100.0, hi=20000.0)
    yaw = math.radians(r.num("yaw_deg", math.degrees(yaw), -360.0, 360.0))
    speed = r.num("speed_mps", speed, lo=0.0, hi=200.0)
    og = spec.get("on_ground", on_ground)
    if not isinstance(og, bool):
        raise DynamicsError("task.start.on_ground: must be true or false")
    if kind in ("rover", "boat") and not og:
        raise DynamicsError(f"task.start.on_ground: a {kind} always starts on the ground/water plane")
    if kind == "fixed_wing" and og:
        raise DynamicsError("task.start.on_ground: fixed-wing take-off is not modelled; start airborne")
    if og:
        p[2] = 0.0
    return StartCondition((p[0], p[1], p[2]), yaw, speed, og)
