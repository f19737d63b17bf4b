"""Built-in controller kernels (control.py): the multirotor mixer and its saturation priorities, and the
first response of each controller to a tracking error (which way it pushes)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from hil_dynamics.models import control, guidance
from hil_dynamics.models import core as C
from hil_dynamics.models.airframe import Airframe, load_airframe
from hil_dynamics.models.tasks import compile_task


def mix(af: Airframe, thrust: float, tq: tuple[float, float, float]) -> np.ndarray:
    u = np.zeros(af.n_act)
    control.mix_multirotor(thrust, tq[0], tq[1], tq[2], af.ACT, af.MIX, u, np.zeros((3, af.n_act)))
    return u


def omega2(af: Airframe, u: np.ndarray) -> np.ndarray:
    """Motor speeds^2 of the commands (eq. 1 at steady state)."""
    return (af.ACT[:, C.A_CR] * u + af.ACT[:, C.A_WB]) ** 2


@pytest.mark.parametrize("name", ["quad_x_f450", "hexa_x"])
def test_the_mixer_delivers_thrust_and_torques_inside_the_motor_range(name: str) -> None:
    af = load_airframe(name)
    demand = np.array([af.mass_kg * 9.8, 0.05, -0.03, 0.01])
    u = mix(af, *demand[:1], tuple(demand[1:]))  # type: ignore[arg-type]
    np.testing.assert_allclose(af.E @ omega2(af, u), demand, rtol=1e-9, atol=1e-12)


def test_under_saturation_roll_is_kept_and_yaw_gives_way() -> None:
    af = load_airframe("quad_x_f450")
    hover = af.mass_kg * 9.8
    u = mix(af, hover, (0.3, 0.0, 0.5))  # a large yaw demand on top of a roll demand
    assert np.all((u >= 0.0) & (u <= 1.0))
    achieved = af.E @ omega2(af, u)
    assert achieved[1] == pytest.approx(0.3, rel=1e-9)  # roll fully
    assert 0.0 < achieved[3] < 0.5  # yaw reduced, same sign
    assert achieved[0] == pytest.approx(hover, rel=1e-9)  # thrust kept while roll fits


def test_a_roll_demand_beyond_the_range_is_scaled_and_stays_a_pure_roll() -> None:
    af = load_airframe("quad_x_f450")
    u = mix(af, af.mass_kg * 9.8, (50.0, 0.0, 0.0))
    assert np.all((u >= 0.0) & (u <= 1.0))
    achieved = af.E @ omega2(af, u)
    assert achieved[1] > 0.0
    assert abs(achieved[2]) < 1e-9 * achieved[1]  # no pitch leaks in
    # the right motors (m1, m4) at the bottom of the range, the left ones (m2, m3) at the top
    np.testing.assert_allclose(u[[0, 3]], 0.0, atol=1e-12)
    np.testing.assert_allclose(u[[1, 2]], 1.0, atol=1e-12)


def step_controller(vehicle: str, task: dict[str, Any], *, pos: Any, vel: Any = (0.0, 0.0, 0.0),
                    yaw_deg: float = 0.0, act: Any = None, leg_start: Any = None) -> tuple[np.ndarray, np.ndarray,
                                                                                          Airframe]:
    """One call of ``control.controller`` at the given state (the first leg begun at ``leg_start``, default
    the state); returns the commands and the trace."""
    af = load_airframe(vehicle)
    cruise = af.G[C.G_FW_VCRUISE] if af.kind == "fixed_wing" else af.G[C.G_GV_VCRUISE]
    legs = compile_task(task, af.kind, float(cruise)).legs
    P = af.P.copy()
    P[C.P_LAT0] = math.radians(47.4)
    P[C.P_H0] = 488.0
    P[C.P_RM] = P[C.P_RN] = 6.37e6
    x = np.zeros(C.X_ACT + af.n_act)
    x[0:3] = pos
    x[3:6] = vel
    x[C.X_Q] = math.cos(math.radians(yaw_deg) / 2)
    x[C.X_Q + 3] = math.sin(math.radians(yaw_deg) / 2)
    if act is not None:
        x[C.X_ACT :] = act
    cs = np.zeros(C.CS_N)
    cs[C.CS_ARMED] = 1.0
    cs[C.CS_T_GROUND] = -1.0
    if leg_start is not None:
        x0 = x.copy()
        x0[0:3] = leg_start
        guidance.mission_update(x0, 0.0, cs, legs, af.kind_id)
    u = np.zeros(af.n_act)
    aux = np.zeros(16)
    dx = np.zeros_like(x)
    C.deriv(x, u, True, np.zeros(3), 1.2, P, af.ACT, af.CP, dx, aux)
    trace = np.zeros(8)
    control.controller(x, 0.0, 1e-3, cs, P, af.ACT, legs, af.G, af.MIX, u, aux, trace,
                       np.zeros((3, af.n_act)), math.tan(af.G[C.G_MAX_TILT]))
    return u, trace, af


def test_a_multirotor_at_its_setpoint_commands_the_hover() -> None:
    af = load_airframe("quad_x_f450")
    w = af.hover_omega_radps(9.8)
    u, trace, _ = step_controller("quad_x_f450", {"type": "hover", "alt_m": 10.0}, pos=(0.0, 0.0, -10.0), act=w)
    np.testing.assert_allclose(u, u[0])  # equal commands: no torque
    np.testing.assert_allclose(trace[:3], [0.0, 0.0, -10.0])
    assert trace[3] == 0.0 and trace[4] == 0.0


def test_a_multirotor_behind_its_setpoint_pitches_nose_down_towards_it() -> None:
    af = load_airframe("quad_x_f450")
    w = af.hover_omega_radps(9.8)
    task = {"type": "hover", "alt_m": 10.0, "position_ne_m": [2.0, 0.0]}  # 2 m north
    u, trace, _ = step_controller("quad_x_f450", task, pos=(0.0, 0.0, -10.0), act=w)
    assert trace[3] == pytest.approx(2.0)
    front, rear = u[[0, 2]], u[[1, 3]]  # m1 front right, m3 front left; m2, m4 at the rear
    assert np.all(front < rear)  # a negative pitch torque: the nose goes down, the thrust tilts north
    np.testing.assert_allclose(u[0], u[2])
    np.testing.assert_allclose(u[1], u[3])


def test_a_fixed_wing_left_of_its_line_banks_right() -> None:
    af = load_airframe("fixed_wing")
    task = {"type": "cruise", "alt_m": 100.0, "heading_deg": 0.0}
    u, trace, _ = step_controller("fixed_wing", task, pos=(0.0, -30.0, -100.0), vel=(25.0, 0.0, 0.0),
                                  leg_start=(-50.0, 0.0, -100.0))
    assert trace[3] == pytest.approx(30.0)  # 30 m west of the northbound line
    ia = int(af.P[C.P_IDX_AIL])
    sgn = 1.0 if af.P[C.P_CRDA] >= 0.0 else -1.0  # aileron sign that makes a positive (right) rolling moment
    assert sgn * u[ia] > 0.0


def test_a_rover_right_of_its_line_steers_left() -> None:
    af = load_airframe("rover")
    u, trace, _ = step_controller("rover", {"type": "cruise", "heading_deg": 0.0, "speed_mps": 2.0},
                                  pos=(0.0, 5.0, -0.1), vel=(2.0, 0.0, 0.0),
                                  leg_start=(-10.0, 0.0, -0.1))
    assert trace[3] == pytest.approx(5.0)
    assert u[int(af.P[C.P_IDX_STEER])] < 0.0  # negative steering: yaw left (FRD z down)
    assert u[int(af.P[C.P_IDX_THR])] > 0.0
