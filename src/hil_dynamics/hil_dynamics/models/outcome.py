"""What happened to the vehicle, read from its true state: ground impact, flip, geofence breach.

``flight_events(truth, limits)`` scans a TruthBatch (any length, any stepping) and returns the
physical events a safety case counts, each with the sim time it first happened:

- ``impact``: the vehicle touches the ground (``on_ground`` rises) with a descent speed above
  ``impact_speed_mps`` or a tilt above ``impact_tilt_deg``, i.e. not a landing but a crash
  (a multirotor's landing gear is rated for ~1 m/s; PX4's land detector expects < 0.5 m/s);
- ``flip``: the tilt (angle between body down and world down) exceeds ``flip_tilt_deg`` in the air;
- ``geofence``: the horizontal distance from home exceeds ``geofence_radius_m`` or the height above
  home exceeds ``geofence_max_height_m`` (None: no fence);
- ``touchdown``: a gentle contact (a landing), for the outcome classes.

The tilt is computed from the quaternion (no Euler singularity). Pure: numpy only; the times come
from the batch.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.frames import quat_normalize, quat_to_dcm
from hil_dynamics.models.state import TruthBatch

__all__ = ["FlightEvent", "FlightLimits", "flight_events", "tilt_deg"]


@dataclass(frozen=True)
class FlightLimits:
    """Thresholds of the physical events (units in the names)."""

    impact_speed_mps: float = 2.0
    impact_tilt_deg: float = 60.0
    flip_tilt_deg: float = 90.0
    geofence_radius_m: float | None = None
    geofence_max_height_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("impact_speed_mps", "impact_tilt_deg", "flip_tilt_deg"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise DynamicsError(f"limits.{name}: {v!r} must be a finite number > 0")
        for name in ("geofence_radius_m", "geofence_max_height_m"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise DynamicsError(f"limits.{name}: {v!r} must be None or a finite number > 0")


@dataclass(frozen=True)
class FlightEvent:
    """One physical event: its kind, time, the figure that triggered it and a readable detail."""

    t_ns: int
    kind: str  # impact | touchdown | flip | geofence
    value: float
    detail: str


def tilt_deg(quat_wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle between body down and world down [deg] of quaternions ``(N, 4)`` (FRD -> NED, any
    non-zero norm)."""
    # R[2, 2] of the FRD->NED rotation: the world-down component of body down
    c = quat_to_dcm(quat_normalize(quat_wxyz))[:, 2, 2]
    return np.asarray(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def flight_events(truth: TruthBatch, limits: FlightLimits | None = None) -> list[FlightEvent]:
    """The impacts, touchdowns, flips and geofence breaches of ``truth``, in time order.

    Each kind is reported at the first sample of each episode (a flip that lasts 2 s is one event;
    a vehicle that lands, takes off and lands again has two touchdowns).
    """
    lim = limits or FlightLimits()
    if len(truth) == 0:
        return []
    t = truth.t_ns
    tilt = tilt_deg(truth.quat_wxyz)
    vd = truth.vel_ned_mps[:, 2]
    ground = truth.on_ground.astype(bool)
    out: list[FlightEvent] = []
    # contacts: rising edges of on_ground; the speed is the largest descent rate just before contact
    rise = np.flatnonzero(ground[1:] & ~ground[:-1]) + 1
    for i in rise:
        j0 = max(0, i - 3)
        speed = float(np.max(vd[j0 : i + 1]))
        tl = float(np.max(tilt[j0 : i + 1]))
        if speed > lim.impact_speed_mps or tl > lim.impact_tilt_deg:
            out.append(FlightEvent(int(t[i]), "impact", speed,
                                   f"ground contact at {speed:.2f} m/s descent, tilt {tl:.0f} deg"))
        else:
            out.append(FlightEvent(int(t[i]), "touchdown", speed, f"ground contact at {speed:.2f} m/s descent"))
    out += _episodes(t, (tilt > lim.flip_tilt_deg) & ~ground, tilt, "flip",
                     lambda v: f"tilt {v:.0f} deg > {lim.flip_tilt_deg:g} deg")
    if lim.geofence_radius_m is not None or lim.geofence_max_height_m is not None:
        horiz = np.hypot(truth.pos_ned_m[:, 0], truth.pos_ned_m[:, 1])
        height = -truth.pos_ned_m[:, 2]
        out_h = horiz > lim.geofence_radius_m if lim.geofence_radius_m is not None else np.zeros(len(t), bool)
        out_v = height > lim.geofence_max_height_m if lim.geofence_max_height_m is not None else np.zeros(len(t), bool)
        out += _episodes(t, out_h | out_v, np.maximum(horiz, height), "geofence",
                         lambda v: f"outside the geofence ({v:.1f} m)")
    out.sort(key=lambda e: (e.t_ns, e.kind))
    return out


def _episodes(t: NDArray[np.int64], mask: NDArray[np.bool_], value: NDArray[np.float64], kind: str,
              detail: Callable[[float], str]) -> list[FlightEvent]:
    starts = np.flatnonzero(mask & ~np.concatenate(([False], mask[:-1])))
    return [FlightEvent(int(t[i]), kind, float(value[i]), detail(float(value[i]))) for i in starts]
