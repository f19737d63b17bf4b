"""The Python API of the DUT: inputs a caller gets wrong are named, malformed samples are counted and dropped."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_autopilot.errors import AutopilotError
from hil_autopilot.models import core as C
from hil_autopilot.models.autopilot import ReferenceAutopilot
from hil_autopilot.models.mission import MissionItem

HOLD = [MissionItem("hold", (0.0, 0.0, -10.0))]
G = np.zeros(3)
A = np.array([0.0, 0.0, -9.81])


def test_bad_counts_instances_and_times_are_named() -> None:
    with pytest.raises(AutopilotError, match=r"n_imu: 4 outside \[1, 3\]"):
        ReferenceAutopilot("quad_x_f450", HOLD, n_imu=4)
    ap = ReferenceAutopilot("quad_x_f450", HOLD)
    with pytest.raises(AutopilotError, match=r"imu instance: 1 outside \[0, 0\] \(1 configured\)"):
        ap.push_imu(1, 0, G, A)
    with pytest.raises(AutopilotError, match=r"push_imu: gyro \(2, 3\) and accel \(3, 3\) must be \(3, 3\)"):
        ap.push_imu(0, np.arange(3), np.zeros((2, 3)), np.zeros((3, 3)))
    ap.update(4_000_000)
    with pytest.raises(AutopilotError, match="update: t_ns 4000000 must increase"):
        ap.update(4_000_000)
    with pytest.raises(AutopilotError, match="airborne_start: quat_wxyz is zero"):
        ap.airborne_start(0, [0, 0, -10], [0, 0, 0], [0, 0, 0, 0])


def test_out_of_order_and_overflowing_samples_are_dropped_and_counted() -> None:
    ap = ReferenceAutopilot("quad_x_f450", HOLD, imu_capacity=8)
    assert ap.push_imu(0, 5_000_000, G, A) == 1
    assert ap.push_imu(0, 4_000_000, G, A) == 0  # older than the newest: dropped
    t = np.arange(6, 16) * 1_000_000
    assert ap.push_imu(0, t, np.zeros((10, 3)), np.tile(A, (10, 1))) == 10  # the ring keeps the newest 8
    assert ap.dropped_samples["imu"] == [1 + 3]
    ap.update(20_000_000)  # consumes what is left without complaint


def test_nan_rows_are_absent_samples() -> None:
    ap = ReferenceAutopilot("quad_x_f450", HOLD)
    ap.airborne_start(0, [0, 0, -10], [0, 0, 0], [1, 0, 0, 0])
    for k in range(1, 101):
        ap.push_imu(0, k * 1_000_000, G + 0.001 * k, A)
        if k % 4 == 0:
            ap.update(k * 1_000_000)
    assert not ap.status().fault_flags & C.F_IMU_TIMEOUT
    for k in range(101, 301):
        ap.push_imu(0, k * 1_000_000, np.full(3, math.nan), A)
        if k % 4 == 0:
            ap.update(k * 1_000_000)
    assert ap.status().fault_flags & C.F_IMU_TIMEOUT
    assert np.all(np.isfinite(ap.estimate().quat_wxyz))


def test_events_are_drained_once_and_named() -> None:
    ap = ReferenceAutopilot("quad_x_f450", HOLD)
    ap.airborne_start(0, [0, 0, -10], [0, 0, 0], [1, 0, 0, 0])
    ap.push_imu(0, 1_000_000, G, A)
    ap.update(4_000_000)
    ev = ap.drain_events()
    assert [(e.kind, e.t_ns) for e in ev] == [("armed", 0), ("mission_item", 4_000_000)]
    assert ev[1].reason == "item 0: hold"
    assert ap.drain_events() == []


def test_ground_alignment_waits_for_the_magnetometer_unless_there_is_none() -> None:
    for n_mag in (1, 0):
        ap = ReferenceAutopilot("quad_x_f450", HOLD, n_mag=n_mag)
        for k in range(1, 1301):
            ap.push_imu(0, k * 1_000_000, G + 1e-4 * (k % 3), A + 1e-3 * (k % 5))
            if k % 4 == 0:
                ap.update(k * 1_000_000)
        aligned = [e for e in ap.drain_events() if e.kind == "aligned"]
        assert bool(aligned) == (n_mag == 0)
        if n_mag == 0:
            assert 1_000_000_000 < aligned[0].t_ns <= 1_008_000_000 and "no magnetometer" in aligned[0].reason
            assert abs(ap.estimate().euler_rpy_rad[2]) < 0.01
            assert ap.estimate().cov_diag[2] > 0.9  # yaw unknown: 1 rad SD
        assert not ap.armed  # no GNSS fix: no auto-arm


@pytest.mark.slow
def test_a_compiled_loop_can_call_the_step() -> None:
    """The core is a plain njit function on arrays: another numba function (a compiled closed loop) calls it."""
    from numba import njit

    @njit
    def loop(n, PRM, ROT, MIX, MIS, X, PC, IB, MB, BB, GB, QI, AUX, CS, EV, EQ, U, R, M, W):  # noqa: ANN001, ANN202
        out = np.empty((n, U.shape[0]))
        for k in range(n):
            C.step((k + 1) * 4_000_000, PRM, ROT, MIX, MIS, X, PC, IB, MB, BB, GB, QI, AUX, CS, EV, EQ, U, R, M, W)
            out[k] = U
        return out

    a, b = ReferenceAutopilot("quad_x_f450", HOLD), ReferenceAutopilot("quad_x_f450", HOLD)
    for ap in (a, b):
        ap.airborne_start(0, [0, 0, -10], [0, 0, 0], [1, 0, 0, 0])
        ap.push_imu(0, np.arange(1, 41) * 1_000_000, np.tile([0.01, -0.02, 0.0], (40, 1)), np.tile(A, (40, 1)))
    got = loop(10, *b.arrays)
    want = np.array([np.r_[a.update((k + 1) * 4_000_000), 1.0] for k in range(10)])
    assert np.array_equal(got, want)
