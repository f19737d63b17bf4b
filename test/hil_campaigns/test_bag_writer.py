"""BagWriter refuses bad requests by name and leaves no metadata when the with-block raises."""

from __future__ import annotations

import numpy as np
import pytest

from hil_campaigns.bag import BagWriter
from hil_campaigns.errors import CampaignError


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
