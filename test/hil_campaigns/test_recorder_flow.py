"""The recorder's flow-control side and its loss count (issue 16 item 3), in one process.

``~/progress`` says ready (-1) only once the progress topic has a publisher and the topic set has
settled, then the oldest of the progress topics' newest log times; ``hil.recorder.lost`` counts the
samples missing from each topic's grid (here: samples skipped on purpose) and leaves out a topic
whose times are not on one grid.
"""

from __future__ import annotations

import json
import os

import pytest
from ros_helpers import spin_until

rclpy = pytest.importorskip("rclpy", reason="rclpy not importable (source scripts/env.sh)")
pytest.importorskip("hil_msgs.msg", reason="hil_msgs not built (scripts/setup.sh) or not sourced")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Int64  # noqa: E402

from hil_campaigns.bag import read_bag  # noqa: E402
from hil_campaigns.nodes.recorder import Recorder  # noqa: E402
from hil_common.qos import QOS_LATCHED as LATCHED  # noqa: E402

pytestmark = pytest.mark.ros
PREFIX = f"/recflow{os.getpid()}"
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _imu(t_ns: int) -> Imu:
    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    m.orientation.w = 1.0
    return m


def test_progress_and_the_loss_count(ros_context, tmp_path):
    pub_node = rclpy.create_node("rec_flow_pub", context=ros_context)
    fast = pub_node.create_publisher(Imu, f"{PREFIX}/fast", RELIABLE)   # 1 kHz grid, 1 ms
    slow = pub_node.create_publisher(Imu, f"{PREFIX}/slow", RELIABLE)   # 100 Hz grid, 10 ms
    odd = pub_node.create_publisher(Imu, f"{PREFIX}/odd", RELIABLE)     # no grid
    progress: list[int] = []
    rec = Recorder(context=ros_context, parameter_overrides=[
        rclpy.parameter.Parameter("output", value=str(tmp_path / "bag")),
        rclpy.parameter.Parameter("topics", value=[f"{PREFIX}/*"]),
        rclpy.parameter.Parameter("stamp_source", value="header"),
        rclpy.parameter.Parameter("discovery_period_s", value=0.05),
        rclpy.parameter.Parameter("progress_topics", value=[f"{PREFIX}/fast", f"{PREFIX}/slow"]),
        rclpy.parameter.Parameter("progress_period_s", value=0.0),
        rclpy.parameter.Parameter("ready_settle_s", value=0.3),
    ])
    pub_node.create_subscription(Int64, "/recorder/progress", lambda m: progress.append(m.data), LATCHED)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(pub_node)
    ex.add_node(rec)
    try:
        assert spin_until(ex, lambda: progress == [-1], 15.0), progress  # ready, nothing written yet
        assert all(p.get_subscription_count() == 1 for p in (fast, slow, odd))
        skipped = {17, 18, 19, 250}
        for k in range(400):
            if k not in skipped:
                fast.publish(_imu(k * 1_000_000))
            if k % 10 == 0 and k != 100:
                slow.publish(_imu(k * 1_000_000))
        for t_ms in (0, 3, 10, 24):
            odd.publish(_imu(t_ms * 1_000_000))
        assert spin_until(ex, lambda: rec.counts.get(f"{PREFIX}/fast") == 396
                           and rec.counts.get(f"{PREFIX}/slow") == 39 and rec.counts.get(f"{PREFIX}/odd") == 4, 15.0)
        # the watermark is the slower topic's newest time: 390 ms
        assert spin_until(ex, lambda: progress[-1] == 390_000_000, 5.0), progress[-5:]
        assert progress == sorted(progress)
    finally:
        rec.destroy_node()
        pub_node.destroy_node()
    bag = read_bag(tmp_path / "bag")
    lost = json.loads(bag.custom_data["hil.recorder.lost"])
    assert lost == {f"{PREFIX}/fast": 4, f"{PREFIX}/slow": 1}  # /odd: steps 3, 7, 14 ms are on no grid
    assert json.loads(bag.custom_data["hil.recorder.grid_ns"]) == {f"{PREFIX}/fast": 1_000_000,
                                                                    f"{PREFIX}/slow": 10_000_000}


def test_hil_report_names_a_lossy_bag_first(tmp_path, capsys):
    from hil_campaigns.bag import BagWriter
    from hil_campaigns.bag.types import typestore
    from hil_campaigns.report import main as report_main

    bag = tmp_path / "bag"
    writer = BagWriter(bag, store=typestore(), custom_data={
        "hil.recorder.lost": json.dumps({"/hil/imu0/imu": 7, "/hil/truth": 0, "/hil/mag0/mag": 2})}).open()
    writer.close()
    assert report_main([str(bag), "--no-plots", "--out", str(tmp_path / "report")]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == "LOSSY bag: 9 samples missing from their topics' grids (/hil/imu0/imu: 7, /hil/mag0/mag: 2)"
