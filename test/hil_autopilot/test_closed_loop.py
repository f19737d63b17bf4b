"""Closed loop: hil_dynamics Simulator + hil_sensors models (default chips) + the DUT every 4 ms.

The DUT flies on its ESTIMATED state; the bounds below are measured on these seeds (README table) with
margin, and are dominated by the GNSS receiver's own Gauss-Markov position error (2.1 m per axis).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from hil_autopilot.models.autopilot import ReferenceAutopilot
from hil_autopilot.models.mission import MissionItem
from hil_campaigns.outcome import tilt_between_deg

pytestmark = pytest.mark.slow

FAILSAFES = ("failsafe_estimator", "failsafe_gnss_loss", "failsafe_motor_cut", "imu_failover")


@pytest.mark.parametrize(("vehicle", "seconds", "bound_h"), [("quad_x_f450", 20.0, 3.0), ("hexa_x", 10.0, 3.0)])
def test_hover_holds_position_on_the_estimate(rig: Any, vehicle: str, seconds: float, bound_h: float) -> None:
    ap = ReferenceAutopilot(vehicle, [MissionItem("hold", (0.0, 0.0, -10.0))])
    lg = rig.ClosedLoop(vehicle, {"type": "hover", "alt_m": 10.0}, ap).run(seconds).arrays()
    err = lg["true_pos"] - np.array([0.0, 0.0, -10.0])
    assert np.hypot(err[:, 0], err[:, 1]).max() < bound_h
    assert np.abs(err[:, 2]).max() < 1.0
    assert tilt_between_deg(lg["est_q"], lg["true_q"]).max() < 3.0
    assert set(lg["mode"]) == {"mission"} and ap.armed
    assert not [e for e in ap.drain_events() if e.kind in FAILSAFES]


def _dist_to_polyline(p: np.ndarray, pts: np.ndarray) -> np.ndarray:
    d = np.full(p.shape[0], np.inf)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        ab = b - a
        s = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(p - (a + s[:, None] * ab), axis=1))
    return d


def test_waypoint_mission_is_flown_in_order_and_on_track(rig: Any) -> None:
    wps = [(20.0, 0.0, -10.0), (20.0, 20.0, -12.0), (0.0, 0.0, -10.0)]
    mission = [MissionItem("goto", w, speed_mps=4.0, acceptance_m=1.0) for w in wps]
    mission.append(MissionItem("hold", wps[-1]))
    ap = ReferenceAutopilot("quad_x_f450", mission)
    lg = rig.ClosedLoop("quad_x_f450", {"type": "hover", "alt_m": 10.0}, ap).run(30.0).arrays()
    items = [e for e in ap.drain_events() if e.kind == "mission_item"]
    assert [e.instance for e in items] == [0, 1, 2, 3]
    assert [e.reason.split(": ")[1] for e in items] == ["goto", "goto", "goto", "hold"]
    track = _dist_to_polyline(lg["true_pos"], np.array([(0.0, 0.0, -10.0), *wps]))
    assert track.max() < 3.5, track.max()
    assert np.linalg.norm(lg["true_pos"][-1] - wps[-1]) < 3.0
    # it got there at the commanded speed, not slower
    assert items[3].t_ns * 1e-9 < 25.0


def test_takeoff_from_the_ground_and_land(rig: Any) -> None:
    mission = [MissionItem("takeoff", (math.nan, math.nan, -5.0), rate_mps=1.0, acceptance_m=0.3),
               MissionItem("hold", (math.nan, math.nan, -5.0), duration_s=3.0),
               MissionItem("land", rate_mps=0.7)]
    ap = ReferenceAutopilot("quad_x_f450", mission)
    lg = rig.ClosedLoop("quad_x_f450", {"type": "takeoff", "alt_m": 5.0}, ap, airborne=False).run(20.0).arrays()
    kinds = [e.kind for e in ap.drain_events()]
    for k in ("aligned", "gnss_aiding_started", "armed", "landed", "disarmed"):
        assert k in kinds, kinds
    assert kinds.index("aligned") < kinds.index("armed") < kinds.index("landed") < kinds.index("disarmed")
    assert "failsafe_motor_cut" not in kinds
    assert lg["true_pos"][:, 2].min() < -4.5  # climbed to ~5 m
    assert lg["true_pos"][-1, 2] > -0.2 and not ap.armed and ap.mode == "landed"
