"""A written bag (MCAP and sqlite3) reads back with the same payloads, log times, tables and custom data."""

from __future__ import annotations

import numpy as np
import pytest

from hil_campaigns.bag import QOS_LATCHED, BagWriter, blank, read_bag
from hil_campaigns.errors import CampaignError


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_written_bag_reads_back_with_the_same_payloads_times_and_metadata(tmp_path, storage, imu_block):
    t, buf, acc = imu_block(500)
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


def test_a_cut_bag_raises_one_campaign_error_naming_it_and_the_repair(tmp_path, imu_block):
    t, buf, _ = imu_block(200)
    with BagWriter(tmp_path / "bag") as bag:
        bag.add_topic("/hil/imu0/imu", "sensor_msgs/msg/Imu")
        bag.write_block("/hil/imu0/imu", t, buf)
    mcap = tmp_path / "bag" / "bag.mcap"
    mcap.write_bytes(mcap.read_bytes()[:-100])  # the footer and part of the summary gone
    with pytest.raises(CampaignError, match=r"bag: not a readable bag \(.*`hil bag repair`") as info:
        read_bag(tmp_path / "bag")
    assert str(info.value).startswith(str(tmp_path / "bag") + ": ")
