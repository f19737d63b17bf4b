"""The estimator on realistic sensor data against truth (open loop: the built-in truth controller flies).

One 40 s flight (take-off from the ground, waypoints, hold) is simulated by hil_dynamics and measured
by the hil_sensors models of the default chips; each test feeds it (or an altered copy) to a fresh
DUT, which aligns on the ground and estimates while the truth controller flies.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hil_autopilot.models import core as C
from hil_autopilot.models.autopilot import ReferenceAutopilot
from hil_autopilot.models.params import load_params
from hil_campaigns.outcome import tilt_between_deg
from hil_common.frames import quat_to_yaw
from hil_dynamics.models.sim import simulate

T_S = 40.0
TASK = {"type": "mission", "legs": [
    {"leg": "takeoff", "alt_m": 10}, {"leg": "goto", "position_ne_m": [20, 0], "speed_mps": 4},
    {"leg": "goto", "position_ne_m": [20, 20], "speed_mps": 4}, {"leg": "hold", "duration_s": 3},
    {"leg": "goto", "position_ne_m": [0, 0], "speed_mps": 4}, {"leg": "hold"}]}


@pytest.fixture(scope="module")
def flight(rig: Any) -> dict[str, Any]:
    truth = simulate("quad_x_f450", TASK, T_S, seed=3)
    sensors = rig.make_sensors(3, seed=3)
    return {"truth": truth, "smp": rig.measure_all(truth, sensors)}


def dut(n_imu: int = 1) -> ReferenceAutopilot:
    p = load_params("quad_x_f450").replace("control", auto_arm=False)  # estimator only: the truth flies
    return ReferenceAutopilot(p, (), n_imu=n_imu, imu_capacity=50_000, capacity=5_000)


def run(rig: Any, flight: dict[str, Any], ap: ReferenceAutopilot, **hooks: Any) -> dict[str, np.ndarray]:
    smp = dict(flight["smp"])
    smp["imu"] = smp["imu"][: ap.n_imu]
    rig.push_all(ap, smp, **hooks)
    return rig.run_estimator(ap, flight["truth"], T_S - 0.1).arrays()


def test_nominal_errors_against_truth(rig: Any, flight: dict[str, Any]) -> None:
    ap = dut()
    lg = run(rig, flight, ap)
    m = lg["t_s"] > 5.0  # aligned at 1 s, converged after a few seconds
    tilt = tilt_between_deg(lg["est_q"], lg["true_q"])[m]
    yaw = rig.wrap_deg(np.degrees(quat_to_yaw(lg["est_q"]) - quat_to_yaw(lg["true_q"])))[m]
    vel = np.linalg.norm(lg["est_vel"] - lg["true_vel"], axis=1)[m]
    hor = np.linalg.norm((lg["est_pos"] - lg["true_pos"])[:, :2], axis=1)[m]
    hgt = np.abs((lg["est_pos"] - lg["true_pos"])[:, 2])[m]
    # the GNSS solution's own horizontal error (Gauss-Markov 2.1 m per axis) bounds what fusion can do
    g = flight["smp"]["gnss"]
    tr = flight["truth"].interp(g.t_ns[g.valid & (g.t_ns > 5e9)])
    lat0, lon0 = np.radians(47.397742), np.radians(8.545594)
    gn = (np.radians(g.clean.lat_deg[g.valid & (g.t_ns > 5e9)]) - lat0) * 6.3675e6
    ge = (np.radians(g.clean.lon_deg[g.valid & (g.t_ns > 5e9)]) - lon0) * 6.3882e6 * np.cos(lat0)
    gnss_err = np.hypot(gn - tr.pos_ned_m[:, 0], ge - tr.pos_ned_m[:, 1]).max()
    assert tilt.max() < 2.5, tilt.max()
    # heading: the magnetometer error budget (scale, misalignment, turn-on bias) and the tilt error times
    # tan(inclination 63.5 deg) in the tilt compensation give a few degrees
    assert np.sqrt(np.mean(yaw**2)) < 3.0 and np.abs(yaw).max() < 4.0, np.abs(yaw).max()
    assert vel.max() < 0.6, vel.max()
    assert hor.max() < gnss_err + 1.0, (hor.max(), gnss_err)
    assert hgt.max() < 1.5, hgt.max()
    health = (C.F_IMU_TIMEOUT | C.F_IMU_STUCK | C.F_IMU_INCONS | C.F_GPS_TIMEOUT | C.F_BARO_TIMEOUT | C.F_NUMERICAL
              | C.F_BAD_ACC_VERT | C.F_MAG_FIELD)
    assert not np.any(lg["flags"][m] & health)
    assert np.mean((lg["flags"][m] & (C.F_REJ_POS | C.F_REJ_VEL | C.F_REJ_HGT)) != 0) < 0.02
    st = ap.status()
    assert st.control_mode_flags & (C.CM_GPS | C.CM_BARO | C.CM_MAG | C.CM_TILT | C.CM_YAW) == \
        C.CM_GPS | C.CM_BARO | C.CM_MAG | C.CM_TILT | C.CM_YAW
    assert st.solution_status_flags & C.SOL_POS_H_ABS and 0.0 <= st.test_ratio_pos < 1.0


def test_biases_converge_to_the_sensor_truth(rig: Any, flight: dict[str, Any]) -> None:
    ap = dut()
    run(rig, flight, ap)
    truth, s = flight["truth"], flight["smp"]["imu"][0]
    moving = np.flatnonzero(np.linalg.norm(truth.vel_ned_mps, axis=1) > 0.2)
    k0 = int(moving[-1]) + 500
    assert k0 < 37_000  # at least 3 s of final hold
    sl = slice(k0, 39_900)  # bias = mean(measured clean - true) over the final hold
    ba = (s.clean.accel_frd_mps2[sl] - truth.specific_force_frd_mps2[sl]).mean(0)
    bg = (s.clean.gyro_frd_radps[sl] - truth.omega_frd_radps[sl]).mean(0)
    e = ap.estimate()
    # roll/pitch gyro biases are observable through tilt; yaw only through the noisy mag heading
    assert np.abs(e.gyro_bias_frd_radps - bg)[:2].max() < 4e-4, (e.gyro_bias_frd_radps, bg)
    assert abs(e.gyro_bias_frd_radps[2] - bg[2]) < 1e-3, (e.gyro_bias_frd_radps, bg)
    # horizontal accel bias trades against tilt (0.1 m/s^2 = 0.6 deg) until the vehicle manoeuvres: weakly
    # observable, as in any GNSS-INS; the vertical one is pinned by baro and GNSS velocity
    assert np.abs(e.accel_bias_frd_mps2 - ba)[:2].max() < 0.1, (e.accel_bias_frd_mps2, ba)
    assert abs(e.accel_bias_frd_mps2[2] - ba[2]) < 0.03, (e.accel_bias_frd_mps2, ba)
    assert np.abs(ba).max() > 0.05  # the sensor's bias is there to be learnt


def test_gnss_outlier_is_rejected_by_the_gate(rig: Any, flight: dict[str, Any]) -> None:
    ap = dut()
    smp = dict(flight["smp"])
    smp["imu"] = smp["imu"][:1]
    g = smp["gnss"]
    rig.push_all(ap, {**smp, "gnss": g}, gnss_keep=lambda t: t < 25_000_000_000)
    # the epoch at 25 s jumps 50 m north; the rest is nominal
    f = g.faulted
    for k in np.flatnonzero(g.valid & (g.t_ns >= 25_000_000_000)):
        dlat = 50.0 / 6.3675e6 * 180.0 / np.pi if g.t_ns[k] == 25_000_000_000 else 0.0
        ap.push_gnss(0, int(g.t_ns[k]), int(f.fix_type[k]), float(f.lat_deg[k]) + dlat, float(f.lon_deg[k]),
                     float(f.alt_m[k]), f.vel_ned_mps[k], float(f.h_acc_m[k]), float(f.v_acc_m[k]),
                     float(f.s_acc_mps[k]), int(f.satellites_used[k]))
    for t in range(4_000_000, 25_000_000_001, 4_000_000):
        ap.update(t)
    before = ap.estimate().pos_ned_m
    ap.update(25_004_000_000)  # the first period after the epoch's stamp takes it
    st = ap.status()
    assert st.fault_flags & C.F_REJ_POS and st.test_ratio_pos > 1.0
    assert abs(st.innov_pos_ne_m[0]) > 40.0
    assert np.linalg.norm(ap.estimate().pos_ned_m - before) < 0.5
    ap.update(25_204_000_000)  # the next, nominal epoch passes again
    assert not ap.status().fault_flags & C.F_REJ_POS


@pytest.mark.parametrize("kind", ["stuck", "null"])
def test_stuck_or_null_accel_raises_fault_flags(rig: Any, flight: dict[str, Any], kind: str) -> None:
    def hook(i: int, t: np.ndarray, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        on = t >= 20_000_000_000
        a[on] = a[np.argmax(on)] if kind == "stuck" else 0.0
        return g, a

    lg = run(rig, flight, dut(), imu_hook=hook)
    t, flags = lg["t_s"], lg["flags"]
    assert not np.any(flags[(t > 2.0) & (t < 20.0)] & C.F_IMU_STUCK)
    first = t[np.argmax((flags & C.F_IMU_STUCK) != 0)]
    assert 20.0 < first < 20.2, first
    # the instance stops fusing aiding through a dead accel (it would be explained by a false tilt): no
    # position is fused any more, so the GNSS timeout follows 2 s later
    assert not np.any(flags[(t > 2.0) & (t < 20.0)] & C.F_GPS_TIMEOUT)
    assert 21.9 < t[np.argmax((flags & C.F_GPS_TIMEOUT) != 0)] < 22.3


def test_sensor_timeouts(rig: Any, flight: dict[str, Any]) -> None:
    def imu_hook(i: int, t: np.ndarray, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        off = t >= 30_000_000_000  # NaN rows are absent samples
        g[off] = np.nan
        a[off] = np.nan
        return g, a

    lg = run(rig, flight, dut(), imu_hook=imu_hook, gnss_keep=lambda t: t < 20_000_000_000,
             baro_keep=lambda t: t < 25_000_000_000)
    t, f = lg["t_s"], lg["flags"]

    def first(bit: int) -> float:
        return float(t[np.argmax((f & bit) != 0)]) if np.any(f & bit) else np.inf

    assert 21.8 < first(C.F_GPS_TIMEOUT) < 21.9  # the last fused epoch at 19.8 s + 2 s timeout
    assert 25.98 < first(C.F_BARO_TIMEOUT) < 26.1  # the last sample at 24.99 s + 1 s
    assert 30.09 < first(C.F_IMU_TIMEOUT) < 30.15  # the last sample at 29.999 s + 0.1 s


def test_three_imus_fail_over_from_an_inconsistent_gyro(rig: Any, flight: dict[str, Any]) -> None:
    ap = dut(3)
    lg = run(rig, flight, ap)
    assert not [e for e in ap.drain_events() if e.kind == "imu_failover"]
    assert ap.selected_instance == 0

    def hook(i: int, t: np.ndarray, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if i == 0:
            g[t >= 15_000_000_000, 0] += 0.3  # rad/s on x
        return g, a

    ap = dut(3)
    lg = run(rig, flight, ap, imu_hook=hook)
    ev = [e for e in ap.drain_events() if e.kind == "imu_failover"]
    assert ev and ev[0].instance in (1, 2) and ev[0].value == 0.0 and ev[0].reason.startswith("selected IMU incons"), ev
    t_fo = ev[0].t_ns * 1e-9
    assert 15.0 < t_fo < 16.5, t_fo
    assert ap.status(0).fault_flags & C.F_IMU_INCONS
    assert not ap.status(1).fault_flags & C.F_IMU_INCONS
    m = lg["t_s"] > t_fo + 0.01
    assert tilt_between_deg(lg["est_q"], lg["true_q"])[m].max() < 2.5  # the estimate in use is good again


def test_same_inputs_give_the_same_estimate(rig: Any, flight: dict[str, Any]) -> None:
    a = run(rig, flight, dut())
    b = run(rig, flight, dut())
    for k in ("est_pos", "est_vel", "est_q", "flags"):
        assert np.array_equal(a[k], b[k])
