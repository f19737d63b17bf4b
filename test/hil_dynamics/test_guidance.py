"""Guidance kernels (guidance.py): the trapezoidal profile, leg switching, vector-field path following."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_dynamics.models import core as C
from hil_dynamics.models import guidance
from hil_dynamics.models.tasks import compile_task


@pytest.mark.parametrize(
    ("tau", "expected"),
    [
        (0.0, (0.0, 0.0, 1.0)),  # at rest, accelerating
        (1.0, (0.5, 1.0, 1.0)),  # s = a t^2 / 2
        (2.0, (2.0, 2.0, 0.0)),  # cruise at vmax from t = vmax / a = 2 s
        (3.5, (5.0, 2.0, 0.0)),
        (6.0, (9.5, 1.0, -1.0)),  # braking: 1 s before the end
        (8.0, (10.0, 0.0, 0.0)),  # arrived
    ],
)
def test_trapezoid_rest_to_rest_profile(tau: float, expected: tuple[float, float, float]) -> None:
    # 10 m at 2 m/s and 1 m/s^2: 2 s up, 3 s cruise, 2 s down = 7 s
    s, v, a, total = guidance.trapezoid(10.0, 2.0, 1.0, tau)
    assert (s, v, a) == pytest.approx(expected, abs=1e-12)
    assert total == pytest.approx(7.0)


def test_trapezoid_short_move_is_a_triangle_and_degenerate_inputs_stay_put() -> None:
    s, v, _, total = guidance.trapezoid(1.0, 2.0, 1.0, 1.0)  # peak 1 m/s at the midpoint, never 2 m/s
    assert (s, v, total) == pytest.approx((0.5, 1.0, 2.0))
    assert guidance.trapezoid(0.0, 2.0, 1.0, 5.0) == (0.0, 0.0, 0.0, 0.0)
    assert guidance.trapezoid(3.0, 0.0, 1.0, 5.0) == (3.0, 0.0, 0.0, 0.0)


def fresh_cs() -> np.ndarray:
    cs = np.zeros(C.CS_N)
    cs[C.CS_ARMED] = 1.0
    cs[C.CS_T_GROUND] = -1.0
    return cs


def at(n: float, e: float, d: float, yaw_deg: float = 0.0) -> np.ndarray:
    x = np.zeros(C.X_ACT + 4)
    x[0:3] = (n, e, d)
    x[C.X_Q] = math.cos(math.radians(yaw_deg) / 2)
    x[C.X_Q + 3] = math.sin(math.radians(yaw_deg) / 2)
    return x


def test_a_leg_without_a_position_starts_where_the_vehicle_is() -> None:
    legs = compile_task({"type": "mission", "legs": [{"leg": "hold", "duration_s": 1.0},
                                                     {"leg": "goto", "position_ne_m": [20.0, 0.0]}]},
                        "multirotor", 3.0).legs
    cs = fresh_cs()
    x = at(3.0, 4.0, -10.0, yaw_deg=30.0)
    assert guidance.mission_update(x, 0.0, cs, legs, C.KIND_MULTIROTOR) == 0
    assert [guidance.leg_target(legs, 0, cs, k) for k in range(3)] == [3.0, 4.0, -10.0]
    assert cs[C.CS_YAW0] == pytest.approx(math.radians(30.0))
    assert guidance.mission_update(x, 0.999, cs, legs, C.KIND_MULTIROTOR) == 0
    assert guidance.mission_update(x, 1.0, cs, legs, C.KIND_MULTIROTOR) == 1  # the hold's 1 s is over
    assert cs[C.CS_T_LEG] == 1.0
    assert guidance.leg_target(legs, 1, cs, 0) == 20.0


def test_a_surface_goto_ends_inside_the_acceptance_radius_or_past_the_line() -> None:
    legs = compile_task({"type": "waypoints", "waypoints": [[20.0, 0.0], [20.0, 20.0]], "acceptance_radius_m": 2.0},
                        "rover", 2.0).legs
    cs = fresh_cs()
    guidance.mission_update(at(0.0, 0.0, 0.0), 0.0, cs, legs, C.KIND_ROVER)
    assert not guidance.leg_done(at(10.0, 0.0, 0.0), 1.0, cs, legs, 0, C.KIND_ROVER)
    assert guidance.leg_done(at(18.5, 0.5, 0.0), 1.0, cs, legs, 0, C.KIND_ROVER)  # 1.6 m from the point
    assert guidance.leg_done(at(21.0, 5.0, 0.0), 1.0, cs, legs, 0, C.KIND_ROVER)  # beyond the end of the line


K_PATH, CHI_INF, K_ORBIT = 0.05, math.radians(60.0), 2.0


def test_line_following_turns_back_towards_the_line_up_to_chi_inf() -> None:
    legs = compile_task({"type": "cruise", "heading_deg": 0.0}, "rover", 2.0).legs
    cs = fresh_cs()
    guidance.mission_update(at(0.0, 0.0, 0.0), 0.0, cs, legs, C.KIND_ROVER)
    leg = int(cs[C.CS_LEG])
    on, err0, ff, rn, re = guidance.path_course(at(50.0, 0.0, 0.0), 0.0, cs, legs, leg, C.KIND_ROVER, K_PATH,
                                                CHI_INF, K_ORBIT, 1.0, 2.0)
    assert (on, err0, ff) == (0.0, 0.0, 0.0)
    assert (rn, re) == (50.0, 0.0)  # the nearest point of the line
    right, err, _, _, _ = guidance.path_course(at(50.0, 10.0, 0.0), 0.0, cs, legs, leg, C.KIND_ROVER, K_PATH,
                                               CHI_INF, K_ORBIT, 1.0, 2.0)
    assert err == pytest.approx(10.0)
    # chi = chi_q - chi_inf 2/pi atan(k e): 10 m right of a north line -> steer left (west of north)
    assert right == pytest.approx(-CHI_INF * 2.0 / math.pi * math.atan(K_PATH * 10.0))
    far, _, _, _, _ = guidance.path_course(at(50.0, 1e6, 0.0), 0.0, cs, legs, leg, C.KIND_ROVER, K_PATH,
                                           CHI_INF, K_ORBIT, 1.0, 2.0)
    assert -CHI_INF <= far < -0.99 * CHI_INF


def test_orbit_following_flies_the_tangent_on_the_circle() -> None:
    legs = compile_task({"type": "circle", "radius_m": 10.0, "center_ne_m": [0.0, 0.0], "direction": "cw"},
                        "boat", 1.5).legs
    cs = fresh_cs()
    x = at(10.0, 0.0, 0.0)  # on the circle, north of the centre
    leg = guidance.mission_update(x, 0.0, cs, legs, C.KIND_BOAT)
    chi, err, ff, rn, re = guidance.path_course(x, 0.0, cs, legs, leg, C.KIND_BOAT, K_PATH, CHI_INF, K_ORBIT,
                                                1.0, 1.5)
    assert chi == pytest.approx(math.pi / 2)  # clockwise seen from above: heading east at the north point
    assert err == pytest.approx(0.0, abs=1e-12)
    assert ff == pytest.approx(1.5 / 10.0)  # turn-rate feed-forward v / r
    assert (rn, re) == pytest.approx((10.0, 0.0))
    inside, err_in, _, _, _ = guidance.path_course(at(5.0, 0.0, 0.0), 0.0, cs, legs, leg, C.KIND_BOAT, K_PATH,
                                                   CHI_INF, K_ORBIT, 1.0, 1.5)
    assert err_in == pytest.approx(5.0)
    assert inside < math.pi / 2  # inside the circle: steer outwards (towards north)
