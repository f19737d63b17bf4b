"""The recorder node writes every published message, byte for byte, and closes on SIGINT/SIGTERM."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import spin_until

rclpy = pytest.importorskip("rclpy", reason="rclpy not importable (source scripts/env.sh)")
pytest.importorskip("hil_msgs.msg", reason="hil_msgs not built (scripts/setup.sh) or not sourced")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import Imu, Temperature  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from hil_campaigns.bag import canonical_cdr, read_bag  # noqa: E402
from hil_campaigns.nodes.recorder import Recorder  # noqa: E402
from hil_msgs.msg import FaultCase, FaultSet  # noqa: E402

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[2]
# a topic prefix of our own (the domain is the ros_context fixture's): other graphs run on this machine
PREFIX = f"/rectest{os.getpid()}"
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _imu(i: int) -> Imu:
    m = Imu()
    m.header.frame_id = "imu0"
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(i * 1_000_000 + 7, 1_000_000_000)
    m.linear_acceleration.x = float(i)
    m.angular_velocity.z = -0.5 * i
    m.orientation.w = 1.0
    return m


def test_recorded_messages_equal_the_published_ones(ros_context, tmp_path):
    pub_node = rclpy.create_node("rec_test_pub", context=ros_context)
    latched = pub_node.create_publisher(FaultSet, f"{PREFIX}/faults/set", LATCHED)
    fault_set = FaultSet(revision=3, faults=[FaultCase(fault_id="f1", target="imu0", mode="bias", magnitude=0.5)])
    latched.publish(fault_set)  # before the recorder exists: it must still get it (transient local)
    imu_pub = pub_node.create_publisher(Imu, f"{PREFIX}/imu0/imu", RELIABLE)
    temp_pub = pub_node.create_publisher(Temperature, f"{PREFIX}/imu0/temperature", RELIABLE)
    rec = Recorder(context=ros_context, custom_data={"hil.seed": "5"}, parameter_overrides=[
        rclpy.parameter.Parameter("output", value=str(tmp_path / "bag")),
        rclpy.parameter.Parameter("topics", value=[f"{PREFIX}/*"]),
        rclpy.parameter.Parameter("exclude", value=[f"{PREFIX}/imu0/temp*"]),
        rclpy.parameter.Parameter("types", value=[f"{PREFIX}/imu0/temperature_given=sensor_msgs/msg/Temperature"]),
        rclpy.parameter.Parameter("stamp_source", value="header"),
        rclpy.parameter.Parameter("discovery_period_s", value=0.05),
    ])
    given_pub = pub_node.create_publisher(Temperature, f"{PREFIX}/imu0/temperature_given", RELIABLE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(pub_node)
    ex.add_node(rec)
    try:
        assert spin_until(ex, lambda: imu_pub.get_subscription_count() > 0
                           and given_pub.get_subscription_count() > 0
                           and rec.counts.get(f"{PREFIX}/faults/set") == 1, 10.0)
        sent = [_imu(i) for i in range(400)]
        for i, msg in enumerate(sent):
            imu_pub.publish(msg)
            temp_pub.publish(Temperature(temperature=float(i)))  # excluded by pattern
            if i % 50 == 0:
                given_pub.publish(Temperature(temperature=20.0 + i))
            if i % 50 == 49:  # bursts within the QoS depth (100): reliable KEEP_LAST loses nothing
                assert spin_until(ex, lambda i=i: rec.counts.get(f"{PREFIX}/imu0/imu") == i + 1, 10.0)
        assert spin_until(ex, lambda: rec.counts.get(f"{PREFIX}/imu0/imu") == 400
                           and rec.counts.get(f"{PREFIX}/imu0/temperature_given") == 8, 10.0), rec.counts
        counts = rec.close()
    finally:
        ex.shutdown()
        rec.destroy_node()
        pub_node.destroy_node()
    assert f"{PREFIX}/imu0/temperature" not in counts
    data = read_bag(tmp_path / "bag")
    imu = data[f"{PREFIX}/imu0/imu"]
    assert len(imu) == 400
    assert imu.raw == [canonical_cdr(serialize_message(m), "sensor_msgs/msg/Imu") for m in sent]
    np.testing.assert_array_equal(imu.t_ns, [i * 1_000_000 + 7 for i in range(400)])  # header stamps
    assert data[f"{PREFIX}/faults/set"].messages()[0].faults[0].fault_id == "f1"
    assert data.custom_data["hil.seed"] == "5"
    assert json.loads(data.custom_data["hil.recorder.counts"])["messages"] == 409


def test_a_bad_parameter_is_refused_with_the_allowed_values(ros_context, tmp_path):
    with pytest.raises(rclpy.exceptions.InvalidParameterValueException, match="storage"):
        Recorder(context=ros_context, parameter_overrides=[
            rclpy.parameter.Parameter("output", value=str(tmp_path / "bag")),
            rclpy.parameter.Parameter("storage", value="rosbag1"),
        ])


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_recorder_process_closes_its_bag_cleanly_on_a_signal(ros_context, tmp_path, sig):
    topic = f"{PREFIX}/sig/imu"
    node_name = f"rec{os.getpid()}_{int(sig)}"
    proc = _start_recorder(ros_context, tmp_path, topic, str(int(sig)), "-p", "status_period_s:=0.1")
    node = rclpy.create_node("rec_sig_pub", context=ros_context)
    pub = node.create_publisher(Imu, topic, RELIABLE)
    status: list[dict] = []
    node.create_subscription(String, f"/{node_name}/counts", lambda m: status.append(json.loads(m.data)), LATCHED)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 30.0), "recorder never subscribed"
        for i in range(200):
            pub.publish(_imu(i))
            if i % 50 == 49:  # bursts within the QoS depth (100)
                assert spin_until(ex, lambda i=i: bool(status) and status[-1]["messages"] == i + 1, 15.0)
        assert spin_until(ex, lambda: bool(status) and status[-1]["messages"] == 200, 15.0), status[-1:]
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ex.shutdown()
        node.destroy_node()
    assert proc.returncode == 0, out
    assert "closed: 200 messages" in out
    data = read_bag(tmp_path / "bag")
    assert len(data[topic]) == 200
    assert json.loads(data.custom_data["hil.recorder.counts"])["topics"] == {topic: 200}


def _start_recorder(context, tmp_path, topic: str, tag: str, *extra: str) -> subprocess.Popen:
    src = [str(ROOT / "src" / p) for p in ("hil_common", "hil_faults", "hil_campaigns")]
    env = dict(os.environ, ROS_DOMAIN_ID=str(context.get_domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=os.pathsep.join([*src, os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen(
        [sys.executable, "-m", "hil_campaigns.nodes.recorder", "--ros-args", "-r", f"__node:=rec{os.getpid()}_{tag}",
         "-p", f"output:={tmp_path / 'bag'}", "-p", f"topics:=[{topic}]", "-p", "stamp_source:=header", *extra],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _publish_for(ex, pub, seconds: float, period_s: float = 0.002, first: int = 0) -> int:
    """Publish _imu(first), _imu(first + 1), ... every ``period_s`` for ``seconds`` of wall time; the
    index after the last one published."""
    i = first
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        pub.publish(_imu(i))
        i += 1
        ex.spin_once(timeout_sec=period_s)
    return i


def _publish_until(ex, pub, condition, timeout_s: float, period_s: float = 0.002, check_s: float = 0.05) -> int:
    """Publish _imu(0), _imu(1), ... every ``period_s`` until ``condition()`` (asked every ``check_s``)
    holds; the number published. Fails after ``timeout_s``."""
    i = 0
    deadline = time.monotonic() + timeout_s
    next_check = time.monotonic()
    while True:
        if time.monotonic() >= next_check:
            if condition():
                return i
            assert time.monotonic() < deadline, f"condition not met after {timeout_s} s ({i} published)"
            next_check = time.monotonic() + check_s
        pub.publish(_imu(i))
        i += 1
        ex.spin_once(timeout_sec=period_s)


def _on_disk(file: Path):
    """What a live recorder's MCAP holds as the OS has it (scan_mcap reads a file without footer and
    stops at a record cut off); None before the file has its header."""
    from hil_campaigns.bag.storage_mcap import McapUnsupported, scan_mcap

    try:
        return scan_mcap(file)
    except (FileNotFoundError, McapUnsupported):
        return None


def test_a_killed_recorder_loses_at_most_the_flush_period(ros_context, tmp_path):
    from hil_campaigns.bag.check import check_bag
    from hil_campaigns.bag.writer import repair_bag

    topic = f"{PREFIX}/kill/imu"
    proc = _start_recorder(ros_context, tmp_path, topic, "kill", "-p", "flush_period_s:=1.0")
    node = rclpy.create_node("rec_kill_pub", context=ros_context)
    pub = node.create_publisher(Imu, topic, RELIABLE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    flushed: list[int] = []  # messages on disk at the last look

    def two_chunks_on_disk() -> bool:  # the live recorder has flushed twice by its period (no size, no close)
        scan = _on_disk(tmp_path / "bag" / "bag.mcap")
        flushed[:] = [sum(scan.counts.values())] if scan is not None else []
        return scan is not None and len(scan.chunk_index) >= 2

    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 30.0), "recorder never subscribed"
        sent = _publish_until(ex, pub, two_chunks_on_disk, 30.0)
        proc.kill()  # SIGKILL: no handler, no close
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ex.shutdown()
        node.destroy_node()
    bag = tmp_path / "bag"
    assert not (bag / "metadata.yaml").exists()
    res = repair_bag(bag)
    data = read_bag(bag)
    got = data[topic].t_ns
    n = len(got)
    np.testing.assert_array_equal(got, [i * 1_000_000 + 7 for i in range(n)])  # a prefix, nothing in between
    assert n >= flushed[0] > 0, (n, flushed)  # everything the recorder had flushed before the kill is kept
    assert res.messages == n and check_bag(bag) == []
    assert "repaired" in data.custom_data["hil.incomplete"]
    print(f"SIGKILL after {sent} published: {flushed[0]} seen on disk, {n} kept, {sent - n} lost")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_metadata_counts_equal_the_files_when_a_signal_stops_a_busy_recorder(ros_context, tmp_path, sig):
    from hil_campaigns.bag.check import check_bag

    topic = f"{PREFIX}/busy/imu"
    node_name = f"rec{os.getpid()}_busy{int(sig)}"
    proc = _start_recorder(ros_context, tmp_path, topic, f"busy{int(sig)}", "-p", "status_period_s:=0.1")
    node = rclpy.create_node("rec_busy_pub", context=ros_context)
    pub = node.create_publisher(Imu, topic, RELIABLE)
    status: list[int] = []  # messages the recorder has written, from its status topic
    node.create_subscription(String, f"/{node_name}/counts", lambda m: status.append(json.loads(m.data)["messages"]),
                             LATCHED)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)

    def receiving() -> bool:  # the recorder's last two reports (0.1 s apart) count more messages each time
        return len(status) >= 3 and status[-1] > status[-2] > status[-3] > 100

    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 30.0), "recorder never subscribed"
        sent = _publish_until(ex, pub, receiving, 30.0, period_s=0.0005, check_s=0.0)
        written = status[-1]
        proc.send_signal(sig)  # while messages are still arriving (they kept arriving up to the last report)
        _publish_for(ex, pub, 0.3, period_s=0.0005, first=sent)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ex.shutdown()
        node.destroy_node()
    assert proc.returncode == 0, out
    bag = tmp_path / "bag"
    assert check_bag(bag) == []  # metadata.yaml per-topic counts = the MCAP's, per-topic order kept
    data = read_bag(bag)
    n = len(data[topic])
    assert n >= written > 100  # everything written before the signal is in the bag: close flushed it
    assert np.all(np.diff(data[topic].t_ns) > 0)  # the stamps of distinct messages, in order
    assert json.loads(data.custom_data["hil.recorder.counts"])["topics"] == {topic: n}
    assert f"closed: {n} messages" in out
    assert "hil.incomplete" not in data.custom_data  # no configured end: a plain stop is not incomplete


def test_a_recorder_stopped_before_its_end_marks_the_bag_incomplete(ros_context, tmp_path):
    from hil_campaigns.bag.writer import incomplete_mark

    def make(name: str, end_s: float, sim: bool) -> Recorder:
        return Recorder(context=ros_context, node_name=name, parameter_overrides=[
            rclpy.parameter.Parameter("output", value=str(tmp_path / name)),
            rclpy.parameter.Parameter("topics", value=[f"{PREFIX}/none/*"]),
            rclpy.parameter.Parameter("use_sim_time", value=sim),
            rclpy.parameter.Parameter("end_s", value=end_s)])

    early = make("early", 5.0, True)  # sim time, no /clock yet: stopped at 0 s of 5
    early.close()
    early.destroy_node()
    done = make("done", 1.0, False)  # system time is long past 1 s
    done.close()
    done.destroy_node()
    mark = incomplete_mark(read_bag(tmp_path / "early").custom_data)
    assert mark is not None and "before its configured end_s 5.000 s" in mark["reason"] and mark["t_reached_ns"] == 0
    assert incomplete_mark(read_bag(tmp_path / "done").custom_data) is None
