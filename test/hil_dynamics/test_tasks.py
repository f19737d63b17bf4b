"""Every airframe flies/drives its tasks with the built-in controller within stated tracking errors.

The errors are the controller log's (``Simulator.run_detailed``): horizontal distance to the position
setpoint (multirotor) or to the path (others), altitude error, speed error; evaluated after a stated
settling time. Values measured at the time of writing are about half the tolerances.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.sim import Simulator
from hil_dynamics.models.tasks import compile_task


def fly(vehicle: str, task: dict[str, Any], duration_s: float):  # noqa: ANN201
    sim = Simulator(vehicle, task, seed=1)
    tb, log = sim.run_detailed(int(duration_s * 1000))
    return sim, tb, log


def after(a: np.ndarray, t_s: float) -> np.ndarray:
    return a[int(t_s * 1000):]


# (vehicle, task, duration s, settle s, max track m, max |alt err| m, max |speed err| m/s)
TRACKING = [
    ("quad_x_f450", {"type": "hover", "alt_m": 10.0}, 5.0, 0.0, 0.01, 0.01, 0.01),
    ("quad_x_f450", {"type": "climb", "alt_m": 10.0, "target_alt_m": 25.0, "rate_mps": 2.0}, 15.0, 0.0,
     0.01, 0.1, 0.1),
    ("quad_x_f450", {"type": "descend", "alt_m": 25.0, "target_alt_m": 10.0, "rate_mps": 2.0}, 15.0, 0.0,
     0.01, 0.1, 0.1),
    ("quad_x_f450", {"type": "cruise", "alt_m": 10.0, "speed_mps": 5.0, "heading_deg": 45.0}, 20.0, 5.0,
     0.3, 0.05, 0.1),
    ("quad_x_f450", {"type": "circle", "alt_m": 10.0, "radius_m": 10.0, "speed_mps": 4.0}, 30.0, 5.0,
     0.25, 0.05, 0.15),
    ("hexa_x", {"type": "circle", "alt_m": 10.0, "radius_m": 10.0, "speed_mps": 4.0}, 25.0, 5.0,
     0.25, 0.05, 0.15),
    ("fixed_wing", {"type": "cruise", "alt_m": 100.0}, 30.0, 5.0, 1.0, 0.5, 0.1),
    ("fixed_wing", {"type": "circle", "alt_m": 100.0, "radius_m": 150.0}, 90.0, 30.0, 1.0, 0.5, 0.1),
    ("fixed_wing", {"type": "climb", "alt_m": 100.0, "target_alt_m": 150.0, "rate_mps": 2.0}, 60.0, 0.0,
     2.0, 3.5, 1.5),
    ("rover", {"type": "cruise", "speed_mps": 2.0}, 20.0, 5.0, 0.01, 0.01, 0.05),
    ("rover", {"type": "circle", "radius_m": 5.0}, 60.0, 20.0, 0.6, 0.01, 0.05),
    ("boat", {"type": "cruise"}, 30.0, 10.0, 0.01, 0.01, 0.1),
    ("boat", {"type": "circle", "radius_m": 10.0}, 90.0, 30.0, 0.8, 0.01, 0.05),
]


@pytest.mark.parametrize(("vehicle", "task", "duration", "settle", "track", "alt", "speed"), TRACKING,
                         ids=[f"{v}-{t['type']}" for v, t, *_ in TRACKING])
def test_airframe_flies_its_task_within_the_stated_tracking_error(
    vehicle: str, task: dict[str, Any], duration: float, settle: float, track: float, alt: float, speed: float
) -> None:
    _, tb, log = fly(vehicle, task, duration)
    assert np.max(after(log.track_err_m, settle)) < track
    assert np.max(np.abs(after(log.alt_err_m, settle))) < alt
    assert np.max(np.abs(after(log.speed_err_mps, settle))) < speed
    assert np.all(np.isfinite(tb.pos_ned_m))


def test_quadrotor_takes_off_from_the_ground_to_the_target_altitude() -> None:
    _, tb, log = fly("quad_x_f450", {"type": "takeoff", "alt_m": 10.0, "rate_mps": 1.0}, 16.0)
    assert tb.on_ground[0] and not tb.on_ground[-1]
    assert tb.pos_ned_m[-1, 2] == pytest.approx(-10.0, abs=0.05)
    assert np.max(np.abs(log.alt_err_m)) < 0.1  # follows the climb profile
    assert np.max(np.hypot(tb.pos_ned_m[:, 0], tb.pos_ned_m[:, 1])) < 0.01


def test_quadrotor_lands_softly_and_disarms() -> None:
    _, tb, log = fly("quad_x_f450", {"type": "land", "alt_m": 10.0, "rate_mps": 0.7}, 20.0)
    touchdown = int(np.argmax(tb.on_ground))
    assert touchdown > 0
    assert tb.vel_ned_mps[touchdown, 2] < 0.8  # touchdown at about the sink rate
    assert tb.on_ground[-1] and not log.armed[-1]
    assert np.max(np.abs(tb.vel_ned_mps[-1])) < 1e-3
    assert np.all(log.actuators[-1] == 0.0)


WAYPOINT_CASES = [
    # vehicle, task, duration, in-leg settling s, max cross-track m, final distance m
    ("quad_x_f450", {"type": "waypoints", "alt_m": 10.0, "speed_mps": 4.0,
                     "waypoints": [[20.0, 0.0], [20.0, 20.0, 15.0], [0.0, 20.0], [0.0, 0.0]]}, 45.0, 0.0, 0.3, 0.1),
    ("hexa_x", {"type": "waypoints", "alt_m": 10.0, "speed_mps": 3.0, "waypoints": [[15.0, 0.0], [15.0, 15.0]]},
     25.0, 0.0, 0.3, 0.1),
    ("fixed_wing", {"type": "waypoints", "alt_m": 100.0,
                    "waypoints": [[600.0, 0.0], [600.0, 600.0, 120.0], [0.0, 600.0]]}, 110.0, 25.0, 5.0, 300.0),
    ("rover", {"type": "waypoints", "waypoints": [[20.0, 0.0], [20.0, 20.0], [0.0, 20.0]]}, 50.0, 5.0, 0.5, 1.5),
    ("boat", {"type": "waypoints", "waypoints": [[30.0, 0.0], [30.0, 30.0], [0.0, 30.0]]}, 90.0, 10.0, 1.0, 3.0),
]


@pytest.mark.parametrize(("vehicle", "task", "duration", "settle", "track", "final"), WAYPOINT_CASES,
                         ids=[c[0] for c in WAYPOINT_CASES])
def test_airframe_reaches_every_waypoint(
    vehicle: str, task: dict[str, Any], duration: float, settle: float, track: float, final: float
) -> None:
    sim, tb, log = fly(vehicle, task, duration)
    n_legs = len(sim.task.legs)
    assert log.leg[-1] == n_legs - 1, "did not reach the last waypoint in time"
    for leg in range(n_legs - 1):  # the goto legs
        rows = np.flatnonzero(log.leg == leg)
        assert rows.size > 0
        rows = rows[int(settle * 1000):]
        if rows.size:
            assert np.max(log.track_err_m[rows]) < track, f"leg {leg}"
    last = np.array(task["waypoints"][-1][:2], dtype=float)
    assert np.hypot(*(tb.pos_ned_m[-1, :2] - last)) < final


def test_a_mission_of_takeoff_goto_orbit_and_land() -> None:
    task = {"type": "mission", "legs": [
        {"leg": "takeoff", "alt_m": 8.0},
        {"leg": "goto", "position_ne_m": [10.0, 0.0], "alt_m": 8.0, "speed_mps": 3.0},
        {"leg": "orbit", "position_ne_m": [10.0, 5.0], "radius_m": 5.0, "speed_mps": 2.0, "duration_s": 8.0},
        {"leg": "hold", "position_ne_m": [10.0, 0.0], "duration_s": 3.0},
        {"leg": "land"},
    ]}
    sim, tb, log = fly("quad_x_f450", task, 50.0)
    assert tb.on_ground[0] and tb.on_ground[-1] and not log.armed[-1]
    assert list(np.unique(log.leg)) == [0.0, 1.0, 2.0, 3.0, 4.0]
    np.testing.assert_allclose(tb.pos_ned_m[-1, :2], [10.0, 0.0], atol=0.1)
    flown = log.leg <= 2  # takeoff, goto and orbit follow smooth references (the hold then steps to its point)
    assert np.max(log.track_err_m[flown]) < 0.3


def test_fixed_wing_hover_task_is_a_loiter_circle() -> None:
    _, tb, log = fly("fixed_wing", {"type": "hover", "alt_m": 100.0}, 60.0)
    r = np.hypot(tb.pos_ned_m[:, 0], tb.pos_ned_m[:, 1])
    assert np.all(np.linalg.norm(tb.airspeed_frd_mps, axis=1) > 20.0)  # never stalls
    assert np.max(np.abs(r[-10_000:] - 120.0)) < 2.0  # default loiter radius


@pytest.mark.parametrize(
    ("kind", "task", "match"),
    [
        ("fixed_wing", {"type": "takeoff"}, "cannot fly 'takeoff'"),
        ("rover", {"type": "hover"}, "cannot fly 'hover'"),
        ("multirotor", {"type": "loop"}, "unknown"),
        ("multirotor", {"type": "circle"}, "radius_m: required"),
        ("multirotor", {"type": "circle", "radius_m": 5, "speed": 2}, "unknown keys"),
        ("multirotor", {"type": "waypoints", "waypoints": [[1, 2, 3, 4]]}, r"waypoints\[0\]"),
        ("multirotor", {"type": "climb", "alt_m": 10, "target_alt_m": 5}, "must be above"),
        ("multirotor", {"type": "mission", "legs": [{"leg": "jump"}]}, "unknown"),
        ("boat", {"type": "mission", "legs": [{"leg": "land"}]}, "cannot fly 'land'"),
        ("fixed_wing", {"type": "cruise", "start": {"on_ground": True}}, "take-off is not modelled"),
    ],
)
def test_a_bad_task_names_the_field_and_the_allowed_values(kind: str, task: dict[str, Any], match: str) -> None:
    with pytest.raises(DynamicsError, match=match):
        compile_task(task, kind, 20.0)


def test_a_task_can_be_given_as_yaml_text() -> None:
    ct = compile_task("type: circle\nradius_m: 7\nspeed_mps: 2\ndirection: ccw\n", "multirotor", 3.0)
    assert ct.legs.shape == (1, 11)
    assert ct.legs[0, 6] == 7.0 and ct.legs[0, 8] == -1.0
    with pytest.raises(DynamicsError, match="not valid YAML"):
        compile_task("type: [circle", "multirotor", 3.0)
