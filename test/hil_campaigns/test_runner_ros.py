"""Same campaign and seed -> identical message payloads offline and over the ROS graph."""

from __future__ import annotations

import os

import pytest

pytest.importorskip("rclpy", reason="rclpy not importable (source scripts/env.sh)")
pytest.importorskip("hil_msgs.msg", reason="hil_msgs not built (scripts/setup.sh) or not sourced")

from hil_campaigns.bag import read_bag  # noqa: E402
from hil_campaigns.campaign import parse_campaign  # noqa: E402
from hil_campaigns.runner import run_campaign  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# every sensor kind, a fault on each (a random noise process, a stuck value, a periodic intermittent
# fault, a position fault), windows well inside the run; 1.1 s so the GNSS gets its fix (TTFF 1 s)
CAMPAIGN = """\
name: cross_mode
seed: 11
duration_s: 1.1
physics_rate_hz: 1000.0
vehicle: quad_x_f450
dut: none  # open loop: these tests check the recording path, not the flight
task: {type: hover, alt_m: 2.0}
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
  baro0: {chip: ms5611, rate_hz: 50.0}
  gnss0: {chip: ublox_m8n, rate_hz: 5.0}
faults:
  - {fault_id: accel-bias, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.5,
     onset_s: 0.3, duration_s: 0.3}
  - {fault_id: gyro-blink, target: imu0, quantity: gyro, axes: z, mode: bias, magnitude: 0.2,
     onset_s: 0.1, duration_s: 0.6, intermittency: periodic, period_s: 0.2, duty: 0.5}
  - {fault_id: mag-noise, target: mag0, quantity: mag, mode: noise, magnitude: 5.0, params: {std: 2.0e-6},
     onset_s: 0.2, duration_s: 0.3}
  - {fault_id: baro-stuck, target: baro0, quantity: pressure, mode: stuck, onset_s: 0.5, duration_s: 0.3}
  - {fault_id: gnss-bias, target: gnss0, quantity: position, axes: xy, mode: bias, magnitude: 3.0,
     onset_s: 0.35, duration_s: 0.5}
"""


def test_offline_and_ros_runs_record_the_same_messages_byte_for_byte(tmp_path):
    campaign = parse_campaign(CAMPAIGN)
    offline = run_campaign(campaign, tmp_path / "offline")
    ros = run_campaign(campaign, tmp_path / "ros", mode="ros", domain_id=120 + os.getpid() % 80)
    a, b = read_bag(offline.bag_path), read_bag(ros.bag_path)
    assert set(a.topics) == set(b.topics)
    assert b.custom_data["hil.mode"] == "ros"
    for key in ("hil.campaign_name", "hil.seed", "hil.sensor_seeds"):
        assert a.custom_data[key] == b.custom_data[key]
    for topic, td in a.topics.items():
        assert len(td) > 0, topic
        assert b[topic].raw == td.raw, f"{topic}: {len(b[topic])} vs {len(td)} messages or payloads differ"
        assert list(b[topic].t_ns) == list(td.t_ns), topic
    assert ros.messages == offline.messages
