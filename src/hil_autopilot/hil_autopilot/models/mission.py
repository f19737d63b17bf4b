"""Mission items of the reference autopilot and their compiled array.

A mission is a list of ``MissionItem`` in local NED metres about home (z down: an altitude of 10 m
is ``z = -10``). ``NaN`` in a position component means "where the vehicle is when the item
starts"; ``yaw_rad`` NaN keeps the current heading (an orbit then faces along the track).

| kind | fields used | done when |
| --- | --- | --- |
| ``hold`` | ``pos_ned_m``, ``duration_s`` (< 0: forever), ``yaw_rad`` | duration elapsed |
| ``goto`` | ``pos_ned_m``, ``speed_mps`` (horizontal limit), ``acceptance_m``, ``yaw_rad`` | within ``acceptance_m`` (3D) |
| ``orbit`` | ``pos_ned_m`` (centre), ``radius_m``, ``speed_mps``, ``direction`` (+1 cw seen from above, -1 ccw), ``duration_s`` | duration elapsed |
| ``takeoff`` | ``pos_ned_m`` (z = target), ``rate_mps`` (climb), ``acceptance_m`` (vertical) | within ``acceptance_m`` of the target height |
| ``land`` | ``pos_ned_m`` (x, y), ``rate_mps`` (descent) | landed (then disarmed) |

After the last item the vehicle holds the last setpoint. ``compile_mission`` turns the list into a
float64 ``(n, core.M_N)`` array, the form the compiled core reads.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hil_autopilot.errors import AutopilotError
from hil_autopilot.models import core as C

__all__ = ["ITEM_KINDS", "MissionItem", "compile_mission"]

ITEM_KINDS = {"hold": C.ITEM_HOLD, "goto": C.ITEM_GOTO, "orbit": C.ITEM_ORBIT, "takeoff": C.ITEM_TAKEOFF,
              "land": C.ITEM_LAND}
_NAN3 = (math.nan, math.nan, math.nan)


@dataclass(frozen=True)
class MissionItem:
    kind: str
    pos_ned_m: tuple[float, float, float] = _NAN3
    speed_mps: float = 3.0
    acceptance_m: float = 0.5
    duration_s: float = -1.0
    yaw_rad: float = math.nan
    radius_m: float = 0.0
    direction: float = 1.0
    rate_mps: float = 1.0


def compile_mission(items: Sequence[MissionItem]) -> NDArray[np.float64]:
    """The ``(n, M_N)`` item array; bad items raise ``AutopilotError`` naming the item and the field."""
    out = np.zeros((len(items), C.M_N))
    for i, it in enumerate(items):
        w = f"mission[{i}]"
        if not isinstance(it, MissionItem):
            raise AutopilotError(f"{w}: must be a MissionItem, got {type(it).__name__}")
        if it.kind not in ITEM_KINDS:
            raise AutopilotError(f"{w}.kind: {it.kind!r} unknown; allowed {list(ITEM_KINDS)}")
        pos = np.asarray(it.pos_ned_m, dtype=float)
        if pos.shape != (3,) or np.any(np.isinf(pos)):
            raise AutopilotError(f"{w}.pos_ned_m: three numbers [n, e, d] m (NaN = current), got {it.pos_ned_m!r}")
        for name, lo, hi in (("speed_mps", 0.0, 50.0), ("acceptance_m", 0.0, 1e4), ("rate_mps", 0.0, 20.0),
                             ("radius_m", 0.0, 1e5), ("duration_s", -1.0, 1e6)):
            v = getattr(it, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise AutopilotError(f"{w}.{name}: {v!r} outside [{lo:g}, {hi:g}]")
        if it.kind == "goto" and (np.any(np.isnan(pos)) or it.speed_mps <= 0.0 or it.acceptance_m <= 0.0):
            raise AutopilotError(f"{w}: a goto needs pos_ned_m, speed_mps > 0 and acceptance_m > 0")
        if it.kind == "orbit" and (np.any(np.isnan(pos[:2])) or it.radius_m <= 0.0 or it.speed_mps <= 0.0):
            raise AutopilotError(f"{w}: an orbit needs the centre pos_ned_m, radius_m > 0 and speed_mps > 0")
        if it.kind == "orbit" and it.direction not in (1.0, -1.0):
            raise AutopilotError(f"{w}.direction: {it.direction!r}; allowed 1 (cw) or -1 (ccw)")
        if it.kind == "takeoff" and (math.isnan(pos[2]) or it.rate_mps <= 0.0 or it.acceptance_m <= 0.0):
            raise AutopilotError(f"{w}: a takeoff needs the target z in pos_ned_m, rate_mps > 0, acceptance_m > 0")
        if it.kind == "land" and it.rate_mps <= 0.0:
            raise AutopilotError(f"{w}.rate_mps: a land needs rate_mps > 0")
        if not (math.isnan(it.yaw_rad) or math.isfinite(it.yaw_rad)):
            raise AutopilotError(f"{w}.yaw_rad: a number or NaN")
        row = out[i]
        row[C.M_KIND] = ITEM_KINDS[it.kind]
        row[C.M_X : C.M_Z + 1] = pos
        row[C.M_SPEED] = it.speed_mps
        row[C.M_ACCEPT] = it.acceptance_m
        row[C.M_DURATION] = it.duration_s
        row[C.M_YAW] = it.yaw_rad
        row[C.M_RADIUS] = it.radius_m
        row[C.M_DIR] = it.direction
        row[C.M_RATE] = it.rate_mps
    return out
