"""TruthBatch: shape checks, slicing, concatenation, zero-order hold and interpolation, dict round trip."""

from __future__ import annotations

import numpy as np
import pytest

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.frames import euler_to_quat, quat_to_euler
from hil_dynamics.models.state import TRUTH_FIELDS, TruthBatch


def make_batch(n: int = 5, t0_ns: int = 0, dt_ns: int = 1_000_000) -> TruthBatch:
    t = t0_ns + dt_ns * np.arange(n, dtype=np.int64)
    yaw = np.linspace(0.0, 1.0, n)
    q = euler_to_quat(np.zeros(n), np.zeros(n), yaw)
    empty = TruthBatch.empty()
    data = {name: np.zeros((n,) + getattr(empty, name).shape[1:]) for name in TRUTH_FIELDS}
    data["t_ns"] = t
    data["pos_ned_m"] = np.stack([np.arange(n, dtype=float), np.zeros(n), -np.arange(n, dtype=float)], axis=1)
    data["quat_wxyz"] = q
    data["euler_rpy_rad"] = quat_to_euler(q)
    data["lat_deg"] = np.full(n, 47.0)
    data["lon_deg"] = (179.9996 + 0.0002 * np.arange(n) + 180.0) % 360.0 - 180.0  # crosses +-180
    data["on_ground"] = np.arange(n) < 2
    return TruthBatch(**data)


def test_every_contract_field_is_present_in_order() -> None:
    assert TRUTH_FIELDS[0] == "t_ns" and TRUTH_FIELDS[-1] == "on_ground"
    assert len(TRUTH_FIELDS) == 21
    b = make_batch()
    assert b.t_ns.dtype == np.int64 and b.on_ground.dtype == np.bool_ and b.quat_wxyz.shape == (5, 4)


def test_a_wrong_shape_or_a_time_going_backwards_is_refused() -> None:
    d = make_batch().to_dict()
    d["pos_ned_m"] = np.zeros((5, 2))
    with pytest.raises(DynamicsError, match="pos_ned_m"):
        TruthBatch.from_dict(d)
    d = make_batch().to_dict()
    d["t_ns"] = d["t_ns"][::-1].copy()
    with pytest.raises(DynamicsError, match="strictly increasing"):
        TruthBatch.from_dict(d)


def test_arrays_are_read_only() -> None:
    b = make_batch()
    with pytest.raises(ValueError, match="read-only"):
        b.pos_ned_m[0, 0] = 1.0


def test_slice_and_concat_are_inverse() -> None:
    b = make_batch(6)
    joined = TruthBatch.concat([b.slice(0, 2), b.slice(2, 6)])
    assert len(joined) == 6
    for name in TRUTH_FIELDS:
        np.testing.assert_array_equal(getattr(joined, name), getattr(b, name))
    with pytest.raises(DynamicsError, match="strictly increasing"):
        TruthBatch.concat([b.slice(2, 6), b.slice(0, 2)])


def test_at_times_holds_the_last_sample_at_or_before() -> None:
    b = make_batch()
    held = b.at_times([0, 999_999, 1_000_000, 3_500_000, 9_000_000])
    np.testing.assert_array_equal(held.pos_ned_m[:, 0], [0.0, 0.0, 1.0, 3.0, 4.0])
    np.testing.assert_array_equal(held.t_ns, [0, 999_999, 1_000_000, 3_500_000, 9_000_000])
    with pytest.raises(DynamicsError, match="before the first sample"):
        b.at_times([-1])


def test_interp_is_linear_and_keeps_the_quaternion_unit() -> None:
    b = make_batch()
    mid = b.interp([500_000, 2_250_000])
    np.testing.assert_allclose(mid.pos_ned_m[:, 0], [0.5, 2.25])
    np.testing.assert_allclose(np.linalg.norm(mid.quat_wxyz, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(mid.euler_rpy_rad[:, 2], [0.125, 0.5625], atol=1e-4)
    # longitude crosses +-180 deg the short way
    np.testing.assert_allclose(mid.lon_deg, [179.9997, -179.99995], atol=1e-9)
    np.testing.assert_array_equal(mid.on_ground, [True, False])
    with pytest.raises(DynamicsError, match="after the last sample"):
        b.interp([4_000_001])


def test_interp_at_the_sample_times_returns_the_samples() -> None:
    b = make_batch()
    same = b.interp(b.t_ns)
    for name in ("pos_ned_m", "quat_wxyz", "lat_deg", "on_ground"):
        np.testing.assert_allclose(getattr(same, name), getattr(b, name), atol=1e-12)


def test_dict_round_trip_and_unknown_keys() -> None:
    b = make_batch()
    again = TruthBatch.from_dict(b.to_dict())
    for name in TRUTH_FIELDS:
        np.testing.assert_array_equal(getattr(again, name), getattr(b, name))
    d = b.to_dict()
    d["speed"] = np.zeros(5)
    with pytest.raises(DynamicsError, match="unknown keys"):
        TruthBatch.from_dict(d)
    assert len(TruthBatch.empty()) == 0
