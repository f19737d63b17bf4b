"""Walking skeleton: dynamics (hover) -> imu node -> fault_injector -> recorder -> rosbag2 (MCAP).

All nodes in one process on one SingleThreadedExecutor, real topics and services, no launch. The
test injects a bias on accel x from t = 2 s for 3 s through the InjectFault service while the graph
runs, and checks from the recorded bag alone that the faulted accel x differs from the clean twin by
the bias inside the window and not at all outside it.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("hil_msgs.srv", reason="hil_msgs not built: run bin/hil setup")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from hil_campaigns.bag import read_bag  # noqa: E402
from hil_campaigns.nodes.recorder import Recorder  # noqa: E402
from hil_dynamics.nodes.dynamics_node import DynamicsNode  # noqa: E402
from hil_faults.nodes.fault_injector import FaultInjector  # noqa: E402
from hil_msgs.msg import FaultCase, VehicleState  # noqa: E402
from hil_msgs.srv import InjectFault  # noqa: E402
from hil_sensors.nodes.imu_node import ImuNode  # noqa: E402

pytestmark = pytest.mark.ros

BIAS_MPS2 = 0.5
ONSET_S, DURATION_S, END_S = 2.0, 3.0, 6.5
RATE_HZ = 250.0
ACCEL_LSB_MPS2 = 9.80665 / 2048  # ICM-20689 at +-16 g: the faulted and clean twins are quantised


def _params(**kw):
    return [Parameter(k, value=v) for k, v in kw.items()]


@pytest.fixture(scope="module")
def compiled_models(tmp_path_factory):
    """Compile the numba kernels (dynamics, chip-rate IMU) before any bounded wait starts: on a fresh
    clone the JIT cache is empty and the first step may take minutes on a loaded 2-core machine.
    A 0.1 s offline run of the default campaign calls every model once."""
    import dataclasses

    from hil_campaigns.campaign import load_campaign
    from hil_campaigns.dut_spec import DutSpec
    from hil_campaigns.runner import run_campaign

    campaign = dataclasses.replace(load_campaign("default"), duration_s=0.1, dut=DutSpec(name="none"))
    run_campaign(campaign, tmp_path_factory.mktemp("warmup"))


def test_a_bias_injected_over_the_service_shows_in_the_bag_only_inside_its_window(tmp_path, compiled_models):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=77)
    bag_dir = tmp_path / "skeleton_bag"
    nodes = []
    executor = SingleThreadedExecutor(context=context)
    try:
        injector = FaultInjector(context=context, parameter_overrides=_params(targets=["imu0"], use_sim_time=True))
        imu = ImuNode(context=context, parameter_overrides=_params(instance="imu0", rate_hz=RATE_HZ, seed=7))
        recorder = Recorder(context=context, parameter_overrides=_params(
            output=str(bag_dir), topics=["/hil/imu0/imu", "/hil/imu0/imu_clean", "/hil/faults/set"],
            stamp_source="header"))
        client_node = rclpy.create_node("skeleton_client", context=context)
        nodes += [injector, imu, recorder, client_node]
        latest = {"t_ns": -1}
        seen_imu: list[int] = []
        client_node.create_subscription(VehicleState, "/hil/truth",
                                        lambda m: latest.__setitem__("t_ns", m.t_ns), 100)
        client_node.create_subscription(
            Imu, "/hil/imu0/imu", lambda m: seen_imu.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), 100)
        for n in nodes:
            executor.add_node(n)
        dynamics = DynamicsNode(context=context, parameter_overrides=_params(
            mode="lockstep", rate_hz=RATE_HZ, max_speed_factor=1.0, task="type: hover\nalt_m: 0\n",
            wait_for_subscribers=2, seed=7))
        nodes.append(dynamics)
        executor.add_node(dynamics)

        def spin_until(cond, timeout_s):
            deadline = time.monotonic() + timeout_s
            while not cond():
                assert time.monotonic() < deadline, "timed out waiting for the graph"
                executor.spin_once(timeout_sec=0.05)

        spin_until(lambda: latest["t_ns"] > 0, 30.0)
        client = client_node.create_client(InjectFault, "/hil/faults/inject")
        spin_until(client.service_is_ready, 10.0)
        req = InjectFault.Request()
        req.fault = FaultCase(target="imu0", quantity="accel", axes_mask=1, layer="measurement", mode="bias",
                              magnitude=BIAS_MPS2, onset_s=ONSET_S, duration_s=DURATION_S, seed=1)
        future = client.call_async(req)
        spin_until(future.done, 10.0)
        assert future.result().accepted, future.result().reason
        assert latest["t_ns"] < ONSET_S * 1e9, "the graph passed the onset before the request was served"
        spin_until(lambda: latest["t_ns"] >= END_S * 1e9, 60.0)
        # stop the clock, let the samples in flight reach the recorder, then close the bag
        executor.remove_node(dynamics)
        spin_until(lambda: seen_imu and seen_imu[-1] >= (END_S - 0.1) * 1e9
                   and recorder.counts.get("/hil/imu0/imu", 0) >= len(seen_imu), 10.0)
        recorder.close()
    finally:
        for n in nodes:
            if n in executor.get_nodes():
                executor.remove_node(n)
            n.destroy_node()
        rclpy.try_shutdown(context=context)

    bag = read_bag(bag_dir)
    faulted = _accel_x(bag, "/hil/imu0/imu")
    clean = _accel_x(bag, "/hil/imu0/imu_clean")
    common = np.intersect1d(faulted[0], clean[0])
    assert len(common) > 0.5 * RATE_HZ * END_S, f"only {len(common)} samples recorded"
    f = dict(zip(*faulted, strict=True))
    c = dict(zip(*clean, strict=True))
    diff = np.array([f[t] - c[t] for t in common])
    t_ns = common
    onset_ns, end_ns, period_ns = int(ONSET_S * 1e9), int((ONSET_S + DURATION_S) * 1e9), int(1e9 / RATE_HZ)
    # Each published sample is the mean of the chip-rate (4 kHz accel) samples of its period
    # (t - period, t]; the fault acts on chip samples from onset_ns (inclusive) to end_ns (exclusive),
    # so the one published sample whose period straddles each edge carries part of the bias.
    edge = ((t_ns >= onset_ns) & (t_ns < onset_ns + period_ns)) | ((t_ns >= end_ns) & (t_ns < end_ns + period_ns))
    inside = (t_ns >= onset_ns + period_ns) & (t_ns < end_ns)
    outside = ~inside & ~edge
    assert inside.sum() > 0.5 * RATE_HZ * DURATION_S and outside.sum() > 0.5 * RATE_HZ * (END_S - DURATION_S)
    np.testing.assert_allclose(diff[inside], BIAS_MPS2, atol=ACCEL_LSB_MPS2)
    np.testing.assert_array_equal(diff[outside], 0.0)
    assert np.all((diff[edge] > 0.0) & (diff[edge] < BIAS_MPS2))
    # the latched FaultSet carries the injected fault
    sets = bag["/hil/faults/set"].messages()
    assert any(f.mode == "bias" and f.target == "imu0" for s in sets for f in s.faults)


def _accel_x(bag, topic):
    msgs = bag[topic].messages()
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in msgs]
    return np.array(stamps, dtype=np.int64), np.array([m.linear_acceleration.x for m in msgs])
