"""metadata.yaml and the MCAP channels record each topic's QoS as rosbag2 does; custom data reads back."""

from __future__ import annotations

import pytest
import yaml

from hil_campaigns.bag import QOS_LATCHED, QOS_RELIABLE, QOS_SENSOR, BagWriter, bag_custom_data, blank
from hil_campaigns.errors import CampaignError

TOPICS = {"/hil/faults/set": ("hil_msgs/msg/FaultSet", QOS_LATCHED),
          "/hil/truth": ("hil_msgs/msg/VehicleState", QOS_RELIABLE),
          "/hil/imu0/imu": ("sensor_msgs/msg/Imu", QOS_SENSOR)}


def _bag(tmp_path):
    with BagWriter(tmp_path / "bag", custom_data={"hil.seed": "7"}) as bag:
        for topic, (msgtype, qos) in TOPICS.items():
            bag.add_topic(topic, msgtype, qos=qos)
            bag.write(topic, 5, blank(msgtype))
    return tmp_path / "bag"


def test_each_topic_offers_its_qos_in_metadata_yaml_and_rosbags_reads_it_back(tmp_path):
    from rosbags.rosbag2 import Reader

    path = _bag(tmp_path)
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    offered = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
               for t in info["topics_with_message_count"]}
    assert [(p["reliability"], p["durability"], p["depth"]) for p in offered["/hil/faults/set"]] == [
        ("reliable", "transient_local", 1)]
    assert [(p["reliability"], p["durability"], p["depth"]) for p in offered["/hil/imu0/imu"]] == [
        ("best_effort", "volatile", 5)]
    assert offered["/hil/truth"][0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}  # rmw's infinite
    with Reader(path) as reader:
        assert {c.topic: list(c.ext.offered_qos_profiles) for c in reader.connections} == {
            topic: [qos] for topic, (_, qos) in TOPICS.items()}


def test_the_mcap_channels_carry_the_same_qos_text_as_metadata_yaml(tmp_path):
    mcap_reader = pytest.importorskip("mcap.reader", reason="mcap (src/hil_faults/requirements.txt) absent")
    path = _bag(tmp_path)
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    offered = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
               for t in info["topics_with_message_count"]}
    with (path / "bag.mcap").open("rb") as f:
        channels = mcap_reader.make_reader(f, validate_crcs=True).get_summary().channels
    assert {c.topic: yaml.safe_load(c.metadata["offered_qos_profiles"]) for c in channels.values()} == offered


def test_custom_data_reads_back_and_a_directory_that_is_not_a_bag_is_refused_by_name(tmp_path):
    assert bag_custom_data(_bag(tmp_path)) == {"hil.seed": "7"}
    (tmp_path / "empty").mkdir()
    with pytest.raises(CampaignError, match=r"empty is not a rosbag2 directory \(no metadata.yaml\)"):
        bag_custom_data(tmp_path / "empty")
