"""Bulk CDR against rosbags serialize_cdr and rclpy serialize_message, byte for byte; canonical padding."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from hil_campaigns.bag import CdrLayout, blank, canonical_cdr, layout_of, stamp_fields
from hil_campaigns.bag.types import typestore
from hil_campaigns.errors import CampaignError

STORE = typestore()


def _random_values(layout: CdrLayout, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name in layout.fields:
        sub = layout.dtype.fields[name][0]
        base, shape = (sub.subdtype if sub.subdtype else (sub, ()))
        size = (n, *shape)
        if base.kind == "f":
            out[name] = rng.normal(scale=1e3, size=size).astype(base)
        elif base.kind == "b":
            out[name] = rng.integers(0, 2, size=size).astype(bool)
        else:
            info = np.iinfo(base)
            out[name] = rng.integers(max(info.min, -(2**31)), min(info.max, 2**31 - 1), size=size).astype(base)
    return out


def _templates() -> dict[str, object]:
    h = blank("std_msgs/msg/Header", frame_id="imu0")
    return {
        "sensor_msgs/msg/Imu": blank("sensor_msgs/msg/Imu", header=h),
        "sensor_msgs/msg/FluidPressure": blank("sensor_msgs/msg/FluidPressure",
                                               header=blank("std_msgs/msg/Header", frame_id="baro0")),
        "sensor_msgs/msg/MagneticField": blank("sensor_msgs/msg/MagneticField",
                                               header=blank("std_msgs/msg/Header", frame_id="mag0")),
        "sensor_msgs/msg/Temperature": blank("sensor_msgs/msg/Temperature", header=h),
        "sensor_msgs/msg/NavSatFix": blank("sensor_msgs/msg/NavSatFix",
                                           header=blank("std_msgs/msg/Header", frame_id="gnss0")),
        "geometry_msgs/msg/TwistWithCovarianceStamped": blank(
            "geometry_msgs/msg/TwistWithCovarianceStamped", header=blank("std_msgs/msg/Header", frame_id="gnss0")),
        "hil_msgs/msg/VehicleState": blank("hil_msgs/msg/VehicleState",
                                           header=blank("std_msgs/msg/Header", frame_id="ned")),
        "hil_msgs/msg/ImuBatch": blank("hil_msgs/msg/ImuBatch", header=h,
                                       gyro_frd_radps=np.zeros(24, np.float32),
                                       accel_frd_mps2=np.zeros(12, np.float32)),
        "hil_msgs/msg/FaultLabel": blank("hil_msgs/msg/FaultLabel", header=h, target="imu0", quantity="accel",
                                         fault_ids=["f1", "spike-2"], modes=["bias", "spike"]),
        "hil_msgs/msg/RawFrame": blank("hil_msgs/msg/RawFrame", chip="icm20689", bus="spi",
                                       data=np.zeros(7, np.uint8), clean_data=np.zeros(7, np.uint8),
                                       fault_mask=np.zeros(0, np.uint8), fault_ids=["c1"]),
    }


TEMPLATES = _templates()


@pytest.mark.parametrize("msgtype", sorted(TEMPLATES))
def test_bulk_cdr_equals_rosbags_serialize_cdr_for_every_row(msgtype):
    layout = layout_of(msgtype, TEMPLATES[msgtype])
    values = _random_values(layout, 40, np.random.default_rng(7))
    buf = layout.encode(values)
    assert buf.shape == (40, layout.size)
    for i in range(40):
        msg = STORE.deserialize_cdr(buf[i].tobytes(), msgtype)
        assert bytes(STORE.serialize_cdr(msg, msgtype)) == buf[i].tobytes()
    table = layout.decode(buf)
    for name, arr in values.items():
        np.testing.assert_array_equal(table[name], arr)
    assert layout.matches(buf).all()


def test_a_nested_message_prefix_takes_its_leaves_in_definition_order():
    layout = layout_of("sensor_msgs/msg/Imu", TEMPLATES["sensor_msgs/msg/Imu"])
    acc = np.arange(6.0).reshape(2, 3)
    buf = layout.encode({**stamp_fields([1_500_000_000, 2]), "linear_acceleration": acc,
                         "orientation": [0.0, 0.0, 0.0, 1.0]})
    msg = STORE.deserialize_cdr(buf[1].tobytes(), "sensor_msgs/msg/Imu")
    assert (msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z) == (3.0, 4.0, 5.0)
    assert msg.orientation.w == 1.0 and msg.header.frame_id == "imu0"
    first = STORE.deserialize_cdr(buf[0].tobytes(), "sensor_msgs/msg/Imu")
    assert (first.header.stamp.sec, first.header.stamp.nanosec) == (1, 500_000_000)


def test_an_unknown_field_is_refused_naming_the_allowed_fields():
    layout = layout_of("sensor_msgs/msg/Temperature", TEMPLATES["sensor_msgs/msg/Temperature"])
    with pytest.raises(CampaignError, match="unknown field 'temp'.*temperature"):
        layout.encode({"temp": np.zeros(3)})
    with pytest.raises(CampaignError, match="needs 3 values"):
        layout_of("sensor_msgs/msg/Imu", TEMPLATES["sensor_msgs/msg/Imu"]).encode(
            {"linear_acceleration": np.zeros((4, 2))})


def test_a_row_with_other_constant_bytes_does_not_match_the_layout():
    layout = layout_of("sensor_msgs/msg/Temperature", TEMPLATES["sensor_msgs/msg/Temperature"])
    other = blank("sensor_msgs/msg/Temperature", header=blank("std_msgs/msg/Header", frame_id="imu1"))
    row = np.frombuffer(bytes(STORE.serialize_cdr(other, "sensor_msgs/msg/Temperature")), np.uint8)
    assert not layout.matches(row[None, :])[0]


def _rclpy_available() -> bool:
    try:
        importlib.import_module("rclpy.serialization")
        importlib.import_module("hil_msgs.msg")
    except ImportError:
        return False
    return True


def _to_rclpy(obj: object, msgtype: str):
    pkg, _, name = msgtype.split("/")
    cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
    out = cls()
    for fname, desc in STORE.get_msgdef(msgtype).fields:
        value = getattr(obj, fname)
        if desc[0].name == "NAME":
            value = _to_rclpy(value, desc[1])
        elif desc[0].name in ("ARRAY", "SEQUENCE") and desc[1][0][0].name == "NAME":
            value = [_to_rclpy(v, desc[1][0][1]) for v in value]
        elif isinstance(value, np.ndarray):
            value = value.tolist() if value.dtype != np.uint8 else bytes(value)
        setattr(out, fname, value)
    return out


@pytest.mark.ros
@pytest.mark.skipif(not _rclpy_available(), reason="rclpy or hil_msgs not importable (source scripts/env.sh)")
@pytest.mark.parametrize("msgtype", sorted(TEMPLATES))
def test_bulk_cdr_equals_rclpy_serialize_message(msgtype):
    from rclpy.serialization import serialize_message

    layout = layout_of(msgtype, TEMPLATES[msgtype])
    buf = layout.encode(_random_values(layout, 8, np.random.default_rng(3)))
    keep = ~layout.pad_mask  # Fast CDR leaves alignment padding uninitialised: all else must be equal
    for i in range(8):
        msg = _to_rclpy(STORE.deserialize_cdr(buf[i].tobytes(), msgtype), msgtype)
        raw = serialize_message(msg)
        assert len(raw) == layout.size
        np.testing.assert_array_equal(np.frombuffer(raw, np.uint8)[keep], buf[i][keep])
        assert canonical_cdr(raw, msgtype) == buf[i].tobytes()


def test_canonical_cdr_zeroes_padding_and_keeps_content():
    layout = layout_of("sensor_msgs/msg/Imu", TEMPLATES["sensor_msgs/msg/Imu"])
    assert layout.pad_mask.any()
    row = layout.encode({"linear_acceleration.x": [2.5]})[0]
    dirty = row.copy()
    dirty[layout.pad_mask] = 0xA5
    assert canonical_cdr(dirty.tobytes(), "sensor_msgs/msg/Imu") == row.tobytes()
    label = blank("hil_msgs/msg/FaultLabel", target="gnss0", fault_ids=["a", "bb", "ccc"], modes=["x", "y", "z"])
    raw = bytes(STORE.serialize_cdr(label, "hil_msgs/msg/FaultLabel"))
    assert canonical_cdr(raw, "hil_msgs/msg/FaultLabel") == raw  # first seen: via rosbags
    assert canonical_cdr(raw, "hil_msgs/msg/FaultLabel") == raw  # then via the cached layout
