"""dynamics_node's recorder flow control (issue 16 item 3): in lockstep with ``recorder_progress`` it
takes no step before the recorder says ready (-1), and never runs more than ``recorder_lead_s`` of
sim time past the recorder's progress, even as fast as possible (``max_speed_factor`` 0)."""

from __future__ import annotations

import pytest
from ros_helpers import new_context, spin_until

rclpy = pytest.importorskip("rclpy", reason="rclpy not importable (source scripts/env.sh)")
pytest.importorskip("hil_msgs.msg", reason="hil_msgs not built (scripts/setup.sh) or not sourced")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Int64  # noqa: E402

from hil_common.qos import QOS_LATCHED  # noqa: E402
from hil_dynamics.nodes.dynamics_node import DynamicsNode  # noqa: E402

pytestmark = pytest.mark.ros
LEAD_S = 0.02




def test_the_dynamics_waits_for_the_recorder():
    ctx = new_context()
    try:
        dyn = DynamicsNode(context=ctx, parameter_overrides=[
            Parameter("mode", value="lockstep"), Parameter("max_speed_factor", value=0.0),
            Parameter("task", value="type: hover\nalt_m: 5\n"), Parameter("rate_hz", value=1000.0),
            Parameter("odom_rate_hz", value=0.0), Parameter("recorder_progress", value="/fake_recorder/progress"),
            Parameter("recorder_lead_s", value=LEAD_S), Parameter("recorder_timeout_s", value=60.0)])
        test = rclpy.create_node("flow_test", context=ctx)
        pub = test.create_publisher(Int64, "/fake_recorder/progress", QOS_LATCHED)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(dyn)
        ex.add_node(test)
        # not ready: no step, however long the executor runs (0.5 s is 500 steps at this rate unheld)
        assert not spin_until(ex, lambda: dyn.sim.t_ns > 0, 0.5)
        assert dyn.recorder_waits > 0
        lead_ns = int(LEAD_S * 1e9)
        for progress_ns in (-1, 0, 5_000_000, 300_000_000):
            pub.publish(Int64(data=progress_ns))
            limit = progress_ns + lead_ns
            assert spin_until(ex, lambda limit=limit: dyn.sim.t_ns + dyn._dt_ns > limit, 10.0), dyn.sim.t_ns
            spin_until(ex, lambda: False, 0.2)  # as fast as possible for 0.2 s more: still held at the limit
            assert limit - dyn._dt_ns < dyn.sim.t_ns <= limit, (progress_ns, dyn.sim.t_ns)
        assert dyn.recorder_timeouts == 0
        dyn.destroy_node()
        test.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
