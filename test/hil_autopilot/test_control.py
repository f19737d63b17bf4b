"""Controller loops (rate, attitude, velocity, position) on TRUE state against hil_dynamics' rigid body.

The DUT's compiled loops are called directly with a state row built from the simulator's truth (no
estimator), the simulator stepped at 1 kHz with the DUT's commands held for each 4 ms period.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_autopilot.models import core as C
from hil_autopilot.models.params import load_params, pack
from hil_dynamics.models.sim import Simulator

DT = 0.004


class Loop:
    def __init__(self, vehicle: str) -> None:
        self.p = load_params(vehicle)
        self.PRM, self.ROT, self.MIX = pack(self.p)
        self.sim = Simulator(vehicle, {"type": "hover", "alt_m": 10.0}, rate_hz=1000.0, seed=0)
        self.CS = np.zeros(C.C_N)
        self.CS[C.C_ARMED] = 1.0
        self.xs = np.zeros(C.X_N)
        self.U = np.zeros(self.p.n_act + 1)
        self.R = np.zeros((3, 3))
        self.row = self.sim.state_row()
        self.CS[C.C_PSP : C.C_PSP + 3] = self.row.pos_ned_m[0]
        self.CS[C.C_VLIM] = 10.0
        self.hover_n = self.p.airframe.mass_kg * self.PRM[C.P_G]
        self.t = 0.0

    def truth_to_state(self) -> None:
        r = self.row
        self.xs[C.X_Q : C.X_Q + 4] = r.quat_wxyz[0]
        self.xs[C.X_V : C.X_V + 3] = r.vel_ned_mps[0]
        self.xs[C.X_P : C.X_P + 3] = r.pos_ned_m[0]
        self.xs[C.X_GMEAN : C.X_GMEAN + 3] = r.omega_frd_radps[0]

    def advance(self) -> None:
        for _ in range(4):
            self.row = self.sim.step(self.U[:-1])
        self.t += DT

    def run_rate(self, rsp: np.ndarray, seconds: float) -> np.ndarray:
        out = []
        for _ in range(int(round(seconds / DT))):
            self.truth_to_state()
            C.rate_control(self.PRM, self.ROT, self.MIX, self.CS, self.xs, DT, rsp.copy(), self.hover_n, self.U)
            self.advance()
            out.append(self.row.omega_frd_radps[0].copy())
        return np.array(out)

    def run_attitude(self, qd: np.ndarray, seconds: float) -> np.ndarray:
        out = []
        rsp = np.zeros(3)
        for _ in range(int(round(seconds / DT))):
            self.truth_to_state()
            C.attitude_control(self.PRM, self.xs[C.X_Q : C.X_Q + 4], qd, rsp)
            C.rate_control(self.PRM, self.ROT, self.MIX, self.CS, self.xs, DT, rsp.copy(),
                           self.hover_n / max(math.cos(self.row.euler_rpy_rad[0, 0]), 0.5), self.U)
            self.advance()
            out.append(self.row.euler_rpy_rad[0].copy())
        return np.array(out)

    def run_full(self, seconds: float) -> tuple[np.ndarray, np.ndarray]:
        pos, vel = [], []
        for _ in range(int(round(seconds / DT))):
            self.truth_to_state()
            C.controller(self.PRM, self.ROT, self.MIX, self.CS, self.xs, self.t, DT, 0, 0, self.U, self.R)
            self.advance()
            pos.append(self.row.pos_ned_m[0].copy())
            vel.append(self.row.vel_ned_mps[0].copy())
        return np.array(pos), np.array(vel)


def step_metrics(y: np.ndarray, target: float) -> tuple[float, float, float]:
    """(time to 90 % [s], overshoot [fraction], time after which y stays within 10 % [s])."""
    t = (np.arange(y.shape[0]) + 1) * DT
    rise = float(t[np.argmax(y >= 0.9 * target)]) if np.any(y >= 0.9 * target) else math.inf
    over = max(0.0, float(y.max() - target) / target)
    outside = np.abs(y - target) > 0.1 * abs(target)
    settle = float(t[np.flatnonzero(outside)[-1]]) if outside.any() else 0.0
    return rise, over, settle


def test_roll_rate_step_rises_fast_with_little_overshoot() -> None:
    lp = Loop("quad_x_f450")
    w = lp.run_rate(np.array([1.0, 0.0, 0.0]), 0.4)
    rise, over, settle = step_metrics(w[:, 0], 1.0)
    assert rise < 0.15 and over < 0.15 and settle < 0.25, (rise, over, settle)
    assert np.abs(w[:, 1:]).max() < 0.15  # the other axes stay put


def test_attitude_step_settles_without_large_overshoot() -> None:
    lp = Loop("quad_x_f450")
    target = math.radians(20.0)
    qd = np.zeros(4)
    C.quat_from_euler(target, 0.0, 0.0, qd)
    rpy = lp.run_attitude(qd, 1.5)
    rise, over, settle = step_metrics(rpy[:, 0], target)
    assert rise < 0.5 and over < 0.15 and settle < 0.8, (rise, over, settle)
    assert np.degrees(np.abs(rpy[:, 1:])).max() < 3.0


def test_yaw_step_is_reached_through_the_weighted_yaw_path() -> None:
    lp = Loop("quad_x_f450")
    target = math.radians(45.0)
    qd = np.zeros(4)
    C.quat_from_euler(0.0, 0.0, target, qd)
    rpy = lp.run_attitude(qd, 3.0)
    rise, over, settle = step_metrics(rpy[:, 2], target)
    assert rise < 1.5 and over < 0.15 and settle < 2.5, (rise, over, settle)


def test_velocity_step_tracks_the_limit() -> None:
    lp = Loop("quad_x_f450")
    lp.CS[C.C_PSP] += 1000.0  # far north: the velocity setpoint saturates at the limit
    lp.CS[C.C_VLIM] = 3.0
    _, vel = lp.run_full(6.0)
    rise, over, settle = step_metrics(vel[:, 0], 3.0)
    assert rise < 3.0 and over < 0.2 and settle < 4.5, (rise, over, settle)
    assert np.abs(vel[-250:, 2]).max() < 0.3  # altitude held meanwhile


@pytest.mark.parametrize("vehicle", ["quad_x_f450", "hexa_x"])
def test_hover_on_true_state_holds_position(vehicle: str) -> None:
    lp = Loop(vehicle)
    p0 = lp.CS[C.C_PSP : C.C_PSP + 3].copy()
    pos, _ = lp.run_full(10.0)
    err = np.linalg.norm(pos - p0, axis=1)
    assert err.max() < 0.1, err.max()
