"""The loosely coupled GNSS/INS filter (pure): integration, outages, fix-type policy, bias estimation."""

from __future__ import annotations

import numpy as np
import pytest

from hil_sensors.errors import SensorError
from hil_sensors.models.gnss_constellation.ins import GnssFixes, InsParams, LooselyCoupledIns
from hil_sensors.models.gnss_constellation.scenario import level_flight_truth, truth_imu

S = 1_000_000_000
GNSS_SIGMA_M = 2.0
ACCEL_BIAS = (0.04, -0.03, 0.06)
GYRO_BIAS = (5e-4, -4e-4, 1e-3)


@pytest.fixture(scope="module")
def flight():
    truth = level_flight_truth(90.0, 100.0, speed_mps=30.0, turn_rate_dps=3.0)
    rng = np.random.default_rng(8)
    f, w = truth_imu(truth, rng, 0.01, 0.001, accel_bias_mps2=ACCEL_BIAS, gyro_bias_radps=GYRO_BIAS)
    return truth, f, w


def _fixes(truth, rng, fix_type=None):
    t = truth.t_ns[::100]
    n = t.size
    pos = truth.pos_ned_m[::100] + rng.normal(0.0, GNSS_SIGMA_M, (n, 3))
    vel = truth.vel_ned_mps[::100] + rng.normal(0.0, 0.05, (n, 3))
    ft = np.full(n, 3) if fix_type is None else fix_type(t)
    return GnssFixes(t, pos, vel, np.full((n, 3), GNSS_SIGMA_M), np.full((n, 3), 0.05), ft)


def _run(truth, f, w, fixes, **kw):
    kw.setdefault("ins_rate_hz", 50.0)
    ins = LooselyCoupledIns(InsParams(**kw), 9.806, truth.pos_ned_m[0], truth.vel_ned_mps[0], truth.quat_wxyz[0])
    res = ins.run(truth.t_ns, f, w, fixes)
    err = np.linalg.norm(res.pos_ned_m - truth.interp(res.t_ns).pos_ned_m, axis=1)
    return res, err


def test_integration_is_more_accurate_than_the_receiver_alone(flight):
    truth, f, w = flight
    fixes = _fixes(truth, np.random.default_rng(1))
    res, err = _run(truth, f, w, fixes)
    late = res.t_ns > 30 * S
    gnss_rms = GNSS_SIGMA_M * np.sqrt(3.0)
    assert np.sqrt(np.mean(err[late] ** 2)) < 0.7 * gnss_rms
    assert np.all(res.fixes_used[1:])  # the fix at the alignment instant is not needed


def test_an_outage_is_bridged_by_the_ins_and_the_error_recovers_after_it(flight):
    truth, f, w = flight
    outage = (35 * S, 60 * S)
    fixes = _fixes(truth, np.random.default_rng(2),
                   lambda t: np.where((t >= outage[0]) & (t < outage[1]), 0, 3))
    res, err = _run(truth, f, w, fixes)
    inside = (res.t_ns >= outage[0]) & (res.t_ns < outage[1])
    before = (res.t_ns >= 30 * S) & (res.t_ns < outage[0])
    after = res.t_ns >= outage[1] + 15 * S
    assert err[inside].max() > 2.0 * np.sqrt(np.mean(err[before] ** 2))  # drift without GNSS
    assert err[inside].max() < 60.0  # bounded by the calibrated biases
    assert np.sqrt(np.mean(err[after] ** 2)) < GNSS_SIGMA_M * np.sqrt(3.0)
    assert not np.any(res.fixes_used[(fixes.t_ns >= outage[0]) & (fixes.t_ns < outage[1])])


def test_dead_reckoning_fixes_are_used_only_when_allowed(flight):
    truth, f, w = flight
    fixes = _fixes(truth, np.random.default_rng(3), lambda t: np.where(t >= 70 * S, 1, 3))
    res2, _ = _run(truth, f, w, fixes, min_fix_type=2)
    res1, _ = _run(truth, f, w, fixes, min_fix_type=1)
    dr = fixes.fix_type == 1
    assert not res2.fixes_used[dr].any() and res1.fixes_used[dr].all()


def test_innovation_gate_rejects_a_position_jump(flight):
    truth, f, w = flight
    fixes = _fixes(truth, np.random.default_rng(4))
    jump = (fixes.t_ns >= 70 * S) & (fixes.t_ns < 75 * S)
    pos = fixes.pos_ned_m.copy()
    pos[jump, 0] += 300.0
    jumped = GnssFixes(fixes.t_ns, pos, fixes.vel_ned_mps, fixes.pos_sigma_m, fixes.vel_sigma_mps, fixes.fix_type)
    res, err = _run(truth, f, w, jumped, gate_sigma=5.0)
    assert not res.fixes_used[jump].any()
    window = (res.t_ns >= 70 * S) & (res.t_ns < 76 * S)
    assert err[window].max() < 10.0
    _, err_open = _run(truth, f, w, jumped)
    assert err_open[window].max() > 20.0


def test_the_vertical_accelerometer_bias_is_estimated(flight):
    truth, f, w = flight
    res, _ = _run(truth, f, w, _fixes(truth, np.random.default_rng(5)))
    assert res.accel_bias_mps2[-1, 2] == pytest.approx(ACCEL_BIAS[2], abs=0.02)


def test_bad_ins_input_is_refused(flight):
    truth, f, w = flight
    with pytest.raises(SensorError, match="min_fix_type"):
        InsParams(min_fix_type=5)
    ins = LooselyCoupledIns(InsParams(), 9.8, np.zeros(3), np.zeros(3), [1.0, 0.0, 0.0, 0.0])
    with pytest.raises(SensorError, match="imu: t_ns"):
        ins.run(truth.t_ns[:10], f[:9], w[:10], _fixes(truth, np.random.default_rng(0)))


def test_the_tool_reports_an_unreadable_bag_and_exits_2(tmp_path, capsys):
    from hil_campaigns.tools.gnss_ins import main

    assert main([str(tmp_path / "no_such_bag")]) == 2
    assert "hil gnss-ins: bag" in capsys.readouterr().err
