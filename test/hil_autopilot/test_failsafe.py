"""Each failsafe fires on its condition in closed loop (the nominal hover in test_closed_loop fires none)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hil_autopilot.models.autopilot import ReferenceAutopilot
from hil_autopilot.models.mission import MissionItem
from hil_autopilot.models.params import load_params

pytestmark = pytest.mark.slow
ONSET_NS = 6_000_000_000
HOVER = {"type": "hover", "alt_m": 10.0}


def fly(rig: Any, seconds: float, params: Any = "quad_x_f450", n_imu: int = 1, **hooks: Any
        ) -> tuple[ReferenceAutopilot, dict[str, np.ndarray], list[Any]]:
    ap = ReferenceAutopilot(params, [MissionItem("hold", (0.0, 0.0, -10.0))], n_imu=n_imu)
    lg = rig.ClosedLoop("quad_x_f450", HOVER, ap, n_imu=n_imu, **hooks).run(seconds).arrays()
    return ap, lg, ap.drain_events()


def first(events: list[Any], kind: str) -> Any:
    hits = [e for e in events if e.kind == kind]
    assert hits, [(e.kind, e.reason) for e in events]
    return hits[0]


def test_gnss_loss_holds_altitude(rig: Any) -> None:
    ap, lg, ev = fly(rig, 14.0, gnss_keep=lambda t: t < ONSET_NS)
    e = first(ev, "failsafe_gnss_loss")
    assert 7.8 <= e.t_ns * 1e-9 < 7.9 and e.reason.startswith("no GNSS position fused")  # last epoch 5.8 s + 2 s
    t = lg["t_s"]
    assert set(lg["mode"][t > 7.9]) == {"altitude_hold"}
    assert np.abs(lg["true_pos"][t > 7.9, 2] + 10.0).max() < 1.0
    assert ap.armed


def test_gnss_loss_with_land_action_descends_and_lands(rig: Any) -> None:
    p = load_params("quad_x_f450").replace("failsafe", gnss_loss_action="land")
    ap, lg, ev = fly(rig, 22.0, params=p, gnss_keep=lambda t: t < ONSET_NS)
    first(ev, "failsafe_gnss_loss")
    assert first(ev, "mode").t_ns <= first(ev, "landed").t_ns
    assert [e.reason for e in ev if e.kind == "mode"][-1] == "descend"
    assert not ap.armed and ap.mode == "landed"
    assert lg["true_pos"][-1, 2] > -0.2


def test_null_accel_triggers_the_estimator_failsafe(rig: Any) -> None:
    def hook(i: int, t: np.ndarray, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a[t >= ONSET_NS] = 0.0
        return g, a

    ap, lg, ev = fly(rig, 20.0, imu_hook=hook)
    e = first(ev, "failsafe_estimator")
    assert 6.1 <= e.t_ns * 1e-9 < 6.2 and e.reason == "IMU data stuck"
    t = lg["t_s"]
    assert set(lg["mode"][(t > 6.2) & (t < 14.0)]) == {"descend"}
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (lg["true_q"][:, 1] ** 2 + lg["true_q"][:, 2] ** 2), -1, 1)))
    assert tilt[(t > 6.2) & (t < 14.0)].max() < 10.0  # level on the gyro alone (no aiding through a dead accel)
    vz = lg["true_vel"][(t > 8.0) & (t < 13.0), 2]
    assert 0.5 < vz.mean() < 1.6 and vz.max() < 2.5  # descending near descend_rate_mps on the baro's climb rate
    assert "failsafe_motor_cut" not in [x.kind for x in ev]
    assert ap.mode == "landed" and lg["true_pos"][-1, 2] > -0.2


def test_accel_offset_trips_the_test_ratios(rig: Any) -> None:
    def hook(i: int, t: np.ndarray, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a[t >= ONSET_NS, 2] += 3.0  # m/s^2 on z: noise stays, so it is not "stuck"
        return g, a

    ap, lg, ev = fly(rig, 12.0, imu_hook=hook)
    assert not [e for e in ev if e.kind == "failsafe_estimator" and e.t_ns < ONSET_NS]
    e = first(ev, "failsafe_estimator")
    assert 6.0 < e.t_ns * 1e-9 < 10.0
    assert e.reason in ("velocity/height test ratio above the limit", "vertical accel fault signature")
    assert ap.mode in ("land", "descend", "landed")


def test_stuck_imu_fails_over_to_a_healthy_instance(rig: Any) -> None:
    def hook(i: int, t: np.ndarray, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if i == 0:
            on = t >= ONSET_NS
            a[on] = 0.0
        return g, a

    ap, lg, ev = fly(rig, 9.0, n_imu=3, imu_hook=hook)
    e = first(ev, "imu_failover")
    assert 6.1 <= e.t_ns * 1e-9 < 6.2 and e.instance in (1, 2) and e.value == 0.0
    assert not [x for x in ev if x.kind.startswith("failsafe")]
    assert set(lg["mode"]) == {"mission"}
    err = lg["true_pos"] - np.array([0.0, 0.0, -10.0])
    assert np.hypot(err[:, 0], err[:, 1]).max() < 3.0 and np.abs(err[:, 2]).max() < 1.0


def test_flip_cuts_the_motors(rig: Any) -> None:
    def hook(i: int, t: np.ndarray, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g[t >= ONSET_NS, 0] *= -1.0  # roll rate sign inverted: the rate loop turns unstable
        return g, a

    ap, lg, ev = fly(rig, 9.0, imu_hook=hook)
    e = first(ev, "failsafe_motor_cut")
    # the tumbling vehicle trips the tilt limit or, falling, the impact detector first
    assert e.reason in ("tilt above the limit", "impact acceleration") and 6.0 < e.t_ns * 1e-9 < 8.0
    assert not ap.armed and ap.mode == "motor_cut"
    assert np.all(lg["u"][lg["t_s"] > e.t_ns * 1e-9 + 0.01] == 0.0)


def test_impact_cuts_the_motors(rig: Any) -> None:
    def motors(t_s: float, u: np.ndarray) -> np.ndarray:
        return np.zeros_like(u) if t_s >= 6.0 else u  # all motors to idle: the vehicle falls

    ap, lg, ev = fly(rig, 10.0, motor_hook=motors)
    e = first(ev, "failsafe_motor_cut")
    assert e.reason == "impact acceleration" and e.value > 40.0
    t_ground = lg["t_s"][np.argmax(lg["true_pos"][:, 2] > -0.3)]
    assert abs(e.t_ns * 1e-9 - t_ground) < 0.1
    assert not ap.armed


def test_accel_scale_fault_is_flagged_and_the_vehicle_lands_on_the_aiding(rig: Any) -> None:
    def hook(i: int, t: np.ndarray, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a[t >= ONSET_NS] *= 1.2  # 20 % scale error: "climbing" at 2 m/s^2 for the estimator
        return g, a

    ap, lg, ev = fly(rig, 18.0, imu_hook=hook)
    flag = [e for e in ev if e.kind == "ekf_flag" and e.reason == "bad_accel_vertical"]
    assert flag and 6.0 < flag[0].t_ns * 1e-9 < 9.0
    fs = first(ev, "failsafe_estimator")
    assert fs.t_ns >= flag[0].t_ns
    assert "failsafe_motor_cut" not in [e.kind for e in ev]
    assert ap.mode == "landed" and not ap.armed
    t = lg["t_s"]
    # with the accel distrusted the estimate follows baro + GNSS: height error stays within 1.5 m
    assert np.abs(lg["est_pos"][t > 9.0, 2] - lg["true_pos"][t > 9.0, 2]).max() < 1.5
