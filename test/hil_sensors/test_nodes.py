"""Sensor nodes, launch-free: each publishes the right message types, frames, stamps and units.

An rclpy context of our own on a private ROS domain, the four sensor nodes and a test node on one
SingleThreadedExecutor; the test node plays a static truth trajectory on /hil/truth and a latched
FaultSet; bounded waits (spin until a condition or a deadline).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from ros_helpers import new_context

try:
    import rclpy
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import FluidPressure, Imu, MagneticField, NavSatFix, Temperature

    from hil_msgs.msg import FaultLabel, FaultSet, GnssStatus, ImuBatch, VehicleState
    HAVE_ROS = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_ROS = False
if HAVE_ROS:  # the project's modules import unguarded: a broken import fails, never skips
    from hil_common.qos import QOS_LATCHED as QOS_FAULT_SET
    from hil_common.qos import QOS_RELIABLE
    from hil_faults.conversions import fault_set_msg
    from hil_sensors.conversions import truth_to_msg
    from hil_sensors.nodes.baro_node import BaroNode
    from hil_sensors.nodes.gnss_node import GnssNode
    from hil_sensors.nodes.imu_node import ImuNode
    from hil_sensors.nodes.mag_node import MagNode

from hil_faults.models.fault import FaultCase
from hil_sensors.errors import SensorError
from hil_sensors.models.config import find_chip_file
from hil_sensors.models.synthetic import static_truth

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(not HAVE_ROS, reason="rclpy or hil_msgs not importable (source scripts/env.sh)")]



class Graph:
    def __init__(self, gnss_chip: str, seconds: float = 0.3) -> None:
        self.ctx = new_context()  # a private domain (test/ros_helpers.py)
        seed = [Parameter("seed", value=3)]
        self.nodes = [cls(context=self.ctx, parameter_overrides=seed) for cls in (ImuNode, MagNode, BaroNode)]
        self.nodes.append(GnssNode(context=self.ctx, parameter_overrides=seed + [Parameter("chip", value=gnss_chip)]))
        self.test = rclpy.create_node("sensor_test", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        for n in [*self.nodes, self.test]:
            self.ex.add_node(n)
        self.got: dict[str, list] = {}
        topics = {
            "/hil/imu0/imu": Imu, "/hil/imu0/imu_clean": Imu, "/hil/imu0/batch": ImuBatch,
            "/hil/imu0/temperature": Temperature, "/hil/imu0/label": FaultLabel,
            "/hil/mag0/mag": MagneticField, "/hil/mag0/mag_clean": MagneticField, "/hil/mag0/label": FaultLabel,
            "/hil/baro0/pressure": FluidPressure, "/hil/baro0/pressure_clean": FluidPressure,
            "/hil/baro0/temperature": Temperature,
            "/hil/gnss0/fix": NavSatFix, "/hil/gnss0/fix_clean": NavSatFix, "/hil/gnss0/vel": TwistWithCovarianceStamped,
            "/hil/gnss0/status": GnssStatus, "/hil/gnss0/label": FaultLabel,
        }
        for name, typ in topics.items():
            self.got[name] = []
            self.test.create_subscription(typ, name, self.got[name].append, QOS_RELIABLE)
        self.truth_pub = self.test.create_publisher(VehicleState, "/hil/truth", QOS_RELIABLE)
        self.fault_pub = self.test.create_publisher(FaultSet, "/hil/faults/set", QOS_FAULT_SET)
        self.truth = static_truth(seconds)

    def close(self) -> None:
        self.ex.shutdown()
        for n in [*self.nodes, self.test]:
            n.destroy_node()
        rclpy.try_shutdown(context=self.ctx)

    def spin_until(self, cond, timeout: float = 10.0) -> bool:  # type: ignore[no-untyped-def]
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.01)
        return bool(cond())

    def wait_for_subscribers(self) -> None:
        assert self.spin_until(lambda: self.truth_pub.get_subscription_count() >= 4)
        for name in self.got:
            assert self.spin_until(lambda n=name: self.test.count_publishers(n) >= 1), name

    def play(self) -> None:
        """Publish the truth one sample at a time, each time until the IMU's messages for it arrived
        (the single executor has to run every node's callbacks; unpaced, the queues would overflow)."""
        imu = self.got["/hil/imu0/imu_clean"]
        for i in range(len(self.truth)):
            self.truth_pub.publish(truth_to_msg(self.truth, i))
            assert self.spin_until(lambda i=i: len(imu) >= i + 1, timeout=5.0), f"no IMU sample for truth {i}"


@pytest.fixture
def graph(tmp_path):
    # the M8N with a hot start of 0 s, so the short run has fixes
    text = find_chip_file("ublox_m8n").read_text().replace("acquisition_time: {value: 1.0", "acquisition_time: {value: 0.0")
    chip = tmp_path / "m8n_hot.yaml"
    chip.write_text(text)
    g = Graph(str(chip))
    yield g
    g.close()


def test_each_node_publishes_the_right_types_frames_stamps_and_units(graph):
    graph.wait_for_subscribers()
    fault = FaultCase(fault_id="mb", target="mag0", mode="bias", magnitude=1e-5, onset_s=0.1, duration_s=0.0)
    graph.fault_pub.publish(fault_set_msg([fault], 1, 0))
    assert graph.spin_until(lambda: len(graph.nodes[1].model._faults) == 1, timeout=5.0)
    graph.play()
    g = graph.got
    assert graph.spin_until(lambda: len(g["/hil/imu0/imu"]) >= 301 and len(g["/hil/gnss0/status"]) >= 2
                            and len(g["/hil/mag0/mag"]) >= 16 and len(g["/hil/baro0/pressure"]) >= 31)

    imu = g["/hil/imu0/imu"]
    assert len(imu) == 301 and all(m.header.frame_id == "imu0" for m in imu)
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in imu]
    assert stamps == list(range(0, 301 * 1_000_000, 1_000_000))  # one per 1 ms of sim time
    az = np.array([m.linear_acceleration.z for m in imu])
    assert np.all(np.abs(az - 9.806) < 0.2)  # FLU: +g up for a level vehicle at rest [m/s^2]
    assert imu[0].linear_acceleration_covariance[0] > 0 and imu[0].orientation_covariance[0] == -1.0
    assert max(abs(m.angular_velocity.x) for m in imu) < 0.05  # rad/s
    batch = g["/hil/imu0/batch"][10]
    assert len(batch.gyro_frd_radps) == 8 * 3 and len(batch.accel_frd_mps2) == 4 * 3
    assert batch.gyro_dt_ns == 125_000 and batch.accel_dt_ns == 250_000
    assert np.mean(batch.accel_frd_mps2[2::3]) == pytest.approx(-9.806, abs=0.2)  # FRD: -g on z
    assert 10.0 < g["/hil/imu0/temperature"][0].temperature < 30.0  # degC

    mag = g["/hil/mag0/mag"]
    assert mag[0].header.frame_id == "mag0"
    b = np.array([[m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z] for m in mag])
    assert 3e-5 < np.linalg.norm(b[0]) < 7e-5  # tesla
    assert b[0, 2] < 0  # FLU: the northern-hemisphere field points down, -z in FLU
    clean = np.array([[m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z] for m in g["/hil/mag0/mag_clean"]])
    n = min(len(b), len(clean))
    t_mag = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in mag[:n]])
    shift = b[:n, 0] - clean[:n, 0]
    assert np.allclose(shift[t_mag >= 0.1], 1e-5, atol=1e-7) and np.all(shift[t_mag < 0.1] == 0.0)
    labels = [m for m in g["/hil/mag0/label"] if m.t_ns >= 100_000_000]
    assert labels and all(m.fault_ids == ["mb"] and m.modes == ["bias"] for m in labels)

    p = g["/hil/baro0/pressure"]
    assert p[0].header.frame_id == "baro0" and 90_000 < p[0].fluid_pressure < 100_000  # Pa at 488 m
    assert p[0].variance > 0
    assert 5.0 < g["/hil/baro0/temperature"][0].temperature < 30.0

    fixes = g["/hil/gnss0/fix_clean"]
    assert fixes[0].header.frame_id == "gnss0"
    st = g["/hil/gnss0/status"]
    assert st[0].fidelity == "simple"
    with_fix = [f for f in g["/hil/gnss0/fix"] if f.status.status >= 0]
    assert all(abs(f.latitude - 47.397742) < 1e-3 and abs(f.longitude - 8.545594) < 1e-3 for f in with_fix)
    assert with_fix and all(f.position_covariance[8] > 0 for f in with_fix)  # m^2
    vel = g["/hil/gnss0/vel"]
    assert len(vel) == len(with_fix) and all(abs(v.twist.twist.linear.z) < 1.0 for v in vel)  # ENU m/s
    assert st[0].satellites_used > 4 and st[0].fix_type == GnssStatus.FIX_3D


def test_a_chip_of_the_wrong_kind_is_refused(ros_context):
    ctx = ros_context  # a fresh context on a private domain, shut down by the fixture (test/conftest.py)
    with pytest.raises(SensorError, match="is a 'baro' chip, this node needs kind 'imu'"):
        ImuNode(context=ctx, parameter_overrides=[Parameter("chip", value="ms5611")])
    with pytest.raises(SensorError, match="parameter 'qos': unknown profile 'fast'"):
        MagNode(context=ctx, parameter_overrides=[Parameter("qos", value="fast")])


def _imu_run(batch_size: int, n_truth: int) -> list:
    """One ImuNode (seed 3) fed n_truth truth samples, then a quiet stream; the imu_clean it published."""
    ctx = new_context()  # a private domain (test/ros_helpers.py)
    try:
        node = ImuNode(context=ctx, parameter_overrides=[Parameter("seed", value=3),
                                                         Parameter("batch_size", value=batch_size)])
        test = rclpy.create_node("batch_test", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(test)
        got: list = []
        test.create_subscription(Imu, "/hil/imu0/imu_clean", got.append, QOS_RELIABLE)
        pub = test.create_publisher(VehicleState, "/hil/truth", QOS_RELIABLE)

        def spin_until(cond, timeout: float) -> bool:  # type: ignore[no-untyped-def]
            end = time.monotonic() + timeout
            while time.monotonic() < end and not cond():
                ex.spin_once(timeout_sec=0.01)
            return bool(cond())

        assert spin_until(lambda: pub.get_subscription_count() >= 1 and test.count_publishers("/hil/imu0/imu_clean") >= 1,
                          10.0)
        truth = static_truth(0.1)
        for i in range(n_truth):
            pub.publish(truth_to_msg(truth, i))
            ex.spin_once(timeout_sec=0.0)
        assert spin_until(lambda: len(got) >= n_truth, 10.0), f"{len(got)} of {n_truth} samples"
        ex.shutdown()
        node.destroy_node()
        test.destroy_node()
        return got
    finally:
        rclpy.try_shutdown(context=ctx)


def test_a_partial_batch_is_published_when_the_truth_stream_goes_quiet_with_the_same_numbers():
    one = _imu_run(batch_size=1, n_truth=15)
    batched = _imu_run(batch_size=10, n_truth=15)  # one full batch of 10, then 5 flushed after batch_flush_s
    stamps = [m.header.stamp.nanosec for m in batched]
    assert stamps == [k * 1_000_000 for k in range(15)]
    def accel(msgs: list) -> list:
        return [(m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z) for m in msgs]

    assert accel(batched) == accel(one)  # batching changes when samples go out, never their numbers


def test_a_bad_batch_flush_is_refused_naming_the_parameter(ros_context):
    ctx = ros_context  # a fresh context on a private domain, shut down by the fixture (test/conftest.py)
    with pytest.raises(SensorError, match="batch_flush_s"):
        ImuNode(context=ctx, parameter_overrides=[Parameter("batch_flush_s", value=0.0)])
