"""Bulk CDR against rosbags and rclpy, the MCAP storage against rosbags and the mcap library."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import numpy as np
import pytest

from hil_campaigns.bag import (
    QOS_LATCHED,
    BagWriter,
    CdrLayout,
    blank,
    canonical_cdr,
    layout_of,
    read_bag,
    stamp_fields,
)
from hil_campaigns.bag.types import find_msg_dir, make_typestore, typestore
from hil_campaigns.errors import CampaignError

STORE = typestore()
ROOT = Path(__file__).resolve().parents[2]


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


# ---------------------------------------------------------------- typestore
def test_typestore_holds_every_hil_msgs_type_with_the_rosidl_hash():
    msg_dir = find_msg_dir()
    names = sorted(p.stem for p in msg_dir.glob("*.msg"))
    assert "VehicleState" in names and "FaultLabel" in names
    for name in names:
        msgtype = f"hil_msgs/msg/{name}"
        assert msgtype in STORE.fielddefs
        desc = msg_dir / f"{name}.json"
        if desc.is_file():  # the installed share/ has rosidl's type description with the hash
            hashes = json.loads(desc.read_text())["type_hashes"]
            expected = next(h["hash_string"] for h in hashes if h["type_name"] == msgtype)
            assert STORE.hash_rihs01(msgtype) == expected


def test_typestore_can_be_built_from_the_source_tree():
    store = make_typestore(ROOT / "src" / "hil_msgs" / "msg")
    assert "hil_msgs/msg/FaultCase" in store.fielddefs


def test_a_directory_without_msg_files_is_refused_by_name(tmp_path):
    with pytest.raises(CampaignError, match="holds no .msg files"):
        find_msg_dir(tmp_path)


# ---------------------------------------------------------------- bulk CDR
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


# ---------------------------------------------------------------- writing and reading bags
def _imu_block(n: int, t0_ns: int = 0, dt_ns: int = 1_000_000):
    layout = layout_of("sensor_msgs/msg/Imu", TEMPLATES["sensor_msgs/msg/Imu"])
    t = t0_ns + np.arange(n, dtype=np.int64) * dt_ns
    acc = np.random.default_rng(1).normal(size=(n, 3))
    return t, layout.encode({**stamp_fields(t), "linear_acceleration": acc}), acc


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_written_bag_reads_back_with_the_same_payloads_times_and_metadata(tmp_path, storage):
    t, buf, acc = _imu_block(500)
    temp = blank("sensor_msgs/msg/Temperature", header=blank("std_msgs/msg/Header", frame_id="imu0"),
                 temperature=31.5)
    with BagWriter(tmp_path / "bag", storage=storage, custom_data={"hil.seed": "42"}) as bag:
        bag.add_topic("/hil/imu0/imu", "sensor_msgs/msg/Imu")
        bag.add_topic("/hil/imu0/temperature", "sensor_msgs/msg/Temperature")
        bag.add_topic("/hil/faults/set", "hil_msgs/msg/FaultSet", qos=QOS_LATCHED)
        bag.write_block("/hil/imu0/imu", t, buf)
        bag.write("/hil/imu0/temperature", 250_000_000, temp)
        bag.write("/hil/faults/set", 0, blank("hil_msgs/msg/FaultSet"))
        bag.set_custom_data("hil.campaign_yaml", "name: x\n")
    assert bag.counts == {"/hil/imu0/imu": 500, "/hil/imu0/temperature": 1, "/hil/faults/set": 1}
    data = read_bag(tmp_path / "bag")
    assert data.storage == storage
    assert data.custom_data == {"hil.seed": "42", "hil.campaign_yaml": "name: x\n"}
    imu = data["/hil/imu0/imu"]
    np.testing.assert_array_equal(imu.t_ns, t)
    assert imu.raw == [row.tobytes() for row in buf]
    table = imu.table()
    np.testing.assert_array_equal(
        np.stack([table[f"linear_acceleration.{a}"] for a in "xyz"], axis=1), acc)
    assert data["/hil/imu0/temperature"].messages()[0].temperature == 31.5
    assert data["/hil/faults/set"].table() is not None or len(data["/hil/faults/set"]) == 1


def test_mcap_chunks_by_time_and_an_independent_reader_validates_the_file(tmp_path):
    mcap_reader = pytest.importorskip("mcap.reader", reason="mcap (src/hil_faults/requirements.txt) absent")
    t, buf, _ = _imu_block(20_000)
    t2, buf2, _ = _imu_block(2_000, t0_ns=500_000, dt_ns=10_000_000)
    with BagWriter(tmp_path / "bag", chunk_bytes=1 << 20, compression="zstd") as bag:
        bag.add_topic("/a", "sensor_msgs/msg/Imu")
        bag.add_topic("/b", "sensor_msgs/msg/Imu")
        bag.write_block("/a", t, buf)
        bag.write_block("/b", t2, buf2)
        for k in range(5):  # single messages interleaved with the blocks, out of order
            bag.write_raw("/b", int(t[-1]) - k * 1_000_000 + 1, buf2[k].tobytes())
    mcap_file = tmp_path / "bag" / "bag.mcap"
    with mcap_file.open("rb") as f:
        reader = mcap_reader.make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 22_005
        assert len(summary.chunk_indexes) > 3
        assert summary.statistics.channel_message_counts == {1: 20_000, 2: 2_005}
        stamps = [m.log_time for _, _, m in reader.iter_messages(log_time_order=True)]
    assert stamps == sorted(stamps) and len(stamps) == 22_005
    with mcap_file.open("rb") as f:  # a linear scan parses every record of the data section
        kinds = {type(r).__name__ for r in mcap_reader.StreamReader(f, validate_crcs=True).records}
    assert {"Header", "Schema", "Channel", "Message", "MessageIndex", "ChunkIndex", "Metadata", "DataEnd", "Footer"} <= kinds
    data = read_bag(tmp_path / "bag")
    merged = np.concatenate([data["/a"].t_ns, data["/b"].t_ns])
    assert merged.size == 22_005
    assert np.all(np.diff(data["/b"].t_ns) >= 0)
    slow = read_bag(tmp_path / "bag", engine="rosbags")  # the fast MCAP reader agrees with rosbags'
    for topic in ("/a", "/b"):
        assert data[topic].raw == slow[topic].raw
        np.testing.assert_array_equal(data[topic].t_ns, slow[topic].t_ns)
    assert list(read_bag(tmp_path / "bag", topics=["/b"]).topics) == ["/b"]


def test_no_message_is_lost_at_chunk_edges_with_wall_clock_stamps(tmp_path):
    t0 = 1_797_165_189_128_642_201  # receive times on the system clock: float64 would round it up
    t, buf, _ = _imu_block(3_000, t0_ns=t0, dt_ns=333_333)
    with BagWriter(tmp_path / "bag", chunk_bytes=64 << 10) as bag:
        bag.add_topic("/a", "sensor_msgs/msg/Imu")
        for ti, row in zip(t.tolist(), buf, strict=True):
            bag.write_raw("/a", ti, row.tobytes())
        bag.write_block("/a", t + 1, buf)
    data = read_bag(tmp_path / "bag")
    assert len(data["/a"]) == 6_000
    np.testing.assert_array_equal(data["/a"].t_ns, np.sort(np.concatenate([t, t + 1])))


def test_bag_writer_refuses_bad_requests_by_name(tmp_path):
    with pytest.raises(CampaignError, match="storage: 'rosbag1' is not one of mcap, sqlite3"):
        BagWriter(tmp_path / "x", storage="rosbag1")
    (tmp_path / "exists").mkdir()
    with pytest.raises(CampaignError, match="exists already"):
        BagWriter(tmp_path / "exists")
    with BagWriter(tmp_path / "ok") as bag:
        with pytest.raises(CampaignError, match="not in the typestore"):
            bag.add_topic("/x", "no_msgs/msg/Nothing")
        bag.add_topic("/x", "sensor_msgs/msg/Imu")
        with pytest.raises(CampaignError, match="already added as sensor_msgs/msg/Imu"):
            bag.add_topic("/x", "sensor_msgs/msg/Temperature")
        with pytest.raises(CampaignError, match="topic /y: not added"):
            bag.write_raw("/y", 0, b"")
        with pytest.raises(CampaignError, match="payload shape"):
            bag.write_block("/x", np.arange(3), np.zeros((2, 10), np.uint8))


def test_an_exception_inside_the_with_block_aborts_without_metadata(tmp_path):
    with pytest.raises(RuntimeError), BagWriter(tmp_path / "bag") as bag:
        bag.add_topic("/x", "sensor_msgs/msg/Imu")
        raise RuntimeError("boom")
    assert not (tmp_path / "bag" / "metadata.yaml").exists()
