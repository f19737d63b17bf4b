"""The MCAP storage against the mcap library's validating reader and rosbags' reader: chunks, indexes, edges."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinition, MessageDefinitionFormat
from rosbags.rosbag2.enums import CompressionMode

from hil_campaigns.bag import BagWriter, read_bag
from hil_campaigns.bag.storage_mcap import McapStorage, scan_mcap


def test_mcap_chunks_by_time_and_an_independent_reader_validates_the_file(tmp_path, imu_block):
    mcap_reader = pytest.importorskip("mcap.reader", reason="mcap (src/hil_faults/requirements.txt) absent")
    t, buf, _ = imu_block(20_000)
    t2, buf2, _ = imu_block(2_000, t0_ns=500_000, dt_ns=10_000_000)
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


def test_no_message_is_lost_at_chunk_edges_with_wall_clock_stamps(tmp_path, imu_block):
    t0 = 1_797_165_189_128_642_201  # receive times on the system clock: float64 would round it up
    t, buf, _ = imu_block(3_000, t0_ns=t0, dt_ns=333_333)
    with BagWriter(tmp_path / "bag", chunk_bytes=64 << 10) as bag:
        bag.add_topic("/a", "sensor_msgs/msg/Imu")
        for ti, row in zip(t.tolist(), buf, strict=True):
            bag.write_raw("/a", ti, row.tobytes())
        bag.write_block("/a", t + 1, buf)
    data = read_bag(tmp_path / "bag")
    assert len(data["/a"]) == 6_000
    np.testing.assert_array_equal(data["/a"].t_ns, np.sort(np.concatenate([t, t + 1])))


def test_a_live_storage_flushes_when_its_period_has_passed_and_not_before(tmp_path):
    now = [1000.0]  # the storage's clock [s], moved by hand
    (tmp_path / "bag").mkdir()
    st = McapStorage(tmp_path / "bag", CompressionMode.NONE, clock=lambda: now[0])
    st.flush_period_s = 1.0
    conn = Connection(id=1, topic="/a", msgtype="std_msgs/msg/String",
                      msgdef=MessageDefinition(MessageDefinitionFormat.MSG, "string data"), digest="", msgcount=0,
                      ext=ConnectionExtRosbag2(serialization_format="cdr", offered_qos_profiles=[]), owner=None)
    st.add_msgtype(conn)
    st.add_connection(conn, "")
    st.write_metadata("early", {})  # as a live BagWriter does: the file's head on disk, the period starts (1000 s)
    file = st.path
    size0 = file.stat().st_size

    def on_disk() -> int:  # messages in the file as the OS holds it (no footer: scan_mcap reads it)
        return sum(scan_mcap(file).counts.values())

    st.write(conn, 1, b"\0\1\0\0\2\0\0\0a\0")
    now[0] = 1000.999
    assert st.flush_due() is False
    st.write(conn, 2, b"\0\1\0\0\2\0\0\0b\0")  # a write before the period's end does not flush either
    assert file.stat().st_size == size0 and on_disk() == 0
    now[0] = 1001.0
    assert st.flush_due() is True  # exactly when the period has passed
    assert file.stat().st_size > size0 and on_disk() == 2
    assert st.flush_due() is False  # nothing pending
    now[0] = 1001.5
    st.write(conn, 3, b"\0\1\0\0\2\0\0\0c\0")
    now[0] = 1001.999  # the period restarted at the flush (1001 s)
    assert st.flush_due() is False and on_disk() == 2
    now[0] = 1002.0
    st.write(conn, 4, b"\0\1\0\0\2\0\0\0d\0")  # the write that finds the period over flushes
    assert on_disk() == 4
    st.close(9, "")
    assert scan_mcap(file).finished
