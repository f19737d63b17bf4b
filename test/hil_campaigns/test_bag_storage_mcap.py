"""The MCAP storage against the mcap library's validating reader and rosbags' reader: chunks, indexes, edges."""

from __future__ import annotations

import numpy as np
import pytest

from hil_campaigns.bag import BagWriter, read_bag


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
