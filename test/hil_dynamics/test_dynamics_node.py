"""dynamics_node, launch-free: lockstep with the built-in controller and with an external autopilot,
realtime pacing, conversions to VehicleState / Odometry, parameter validation.

A private rclpy context on a private ROS domain; the node under test and a test node on one
SingleThreadedExecutor; bounded waits (spin until a condition or a deadline).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest
from ros_helpers import new_context

try:
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from hil_msgs.msg import ActuatorCommand, VehicleState
    HAVE_ROS = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_ROS = False
if HAVE_ROS:  # the project's modules import unguarded: a broken import fails, never skips
    from hil_common.qos import QOS_COMMAND as QOS_CMD
    from hil_dynamics.conversions import (
        actuators_from_msg,
        odometry_from_truth,
        truth_from_msg,
        truth_from_msgs,
        truth_to_msg,
    )
    from hil_dynamics.nodes.dynamics_node import DynamicsNode

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.frames import quat_ned_frd_to_enu_flu
from hil_dynamics.models.sim import Simulator, simulate
from hil_dynamics.models.state import TRUTH_FIELDS

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(not HAVE_ROS, reason="rclpy or hil_msgs not importable (source scripts/env.sh)")]



class Graph:
    def __init__(self, **params: Any) -> None:
        self.ctx = new_context()  # a private domain (test/ros_helpers.py)
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.node = DynamicsNode(context=self.ctx, parameter_overrides=overrides)
        self.test = rclpy.create_node("dynamics_test", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.test)
        self.truth: list[VehicleState] = []
        self.clock: list[Clock] = []
        self.odom: list[Odometry] = []
        # deep reader queues: the single executor takes one message per subscription per wait, so the
        # test node drains in bursts; the node's own QoS (reliable) is unchanged
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000, reliability=ReliabilityPolicy.RELIABLE)
        self.test.create_subscription(VehicleState, "/hil/truth", self.truth.append, deep)
        self.test.create_subscription(Clock, "/clock", self.clock.append, deep)
        self.test.create_subscription(Odometry, "/hil/odom", self.odom.append, deep)
        self.cmd = self.test.create_publisher(ActuatorCommand, "/hil/actuators", QOS_CMD)

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.test.destroy_node()
        rclpy.try_shutdown(context=self.ctx)

    def spin_until(self, cond, timeout: float = 10.0) -> bool:  # type: ignore[no-untyped-def]
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.005)
        return bool(cond())


def count_ticks(timer: Any) -> list[int]:
    """``[n]``: how many times ``timer``'s callback has run from now on (the executor calls ``timer.callback``)."""
    ticks, inner = [0], timer.callback

    def counted() -> None:
        ticks[0] += 1
        inner()

    timer.callback = counted
    return ticks


@pytest.fixture
def make_graph():
    graphs: list[Graph] = []

    def make(**params: Any) -> Graph:
        g = Graph(**params)
        graphs.append(g)
        return g

    yield make
    for g in graphs:
        g.close()


def test_lockstep_with_the_builtin_controller_publishes_every_step_and_the_clock(make_graph) -> None:
    g = make_graph(mode="lockstep", max_speed_factor=1.0, duration_s=0.3, odom_rate_hz=100.0, wait_for_subscribers=1,
                   task="type: circle\nalt_m: 10\nradius_m: 5\nspeed_mps: 2\n")
    assert g.spin_until(lambda: len(g.truth) >= 300, timeout=20.0)
    ticks = count_ticks(g.node.timer)
    assert g.spin_until(lambda: ticks[0] >= 25)  # nothing after duration_s, however often the timer runs
    assert g.node.steps == 300
    t = [m.t_ns for m in g.truth]
    assert t == list(range(0, 300 * 1_000_000, 1_000_000))  # every physics step, in order, none twice
    assert g.clock[-1].clock.sec * 10**9 + g.clock[-1].clock.nanosec == t[-1]
    assert 28 <= len(g.odom) <= 31 and g.odom[0].header.frame_id == "map"
    # the same numbers as the offline run
    offline = simulate("quad_x_f450", {"type": "circle", "alt_m": 10, "radius_m": 5, "speed_mps": 2}, 0.3, seed=0)
    online = truth_from_msgs(g.truth)
    for name in TRUTH_FIELDS:
        np.testing.assert_allclose(getattr(online, name), getattr(offline, name), rtol=0, atol=0, err_msg=name)


def test_lockstep_with_an_external_autopilot_waits_for_each_command(make_graph) -> None:
    """PX4's lockstep (gazebo-classic's rule): paced on the ground, disarmed, until the autopilot's
    first command; from then on a command stamped with the newest state releases one step."""
    g = make_graph(mode="lockstep", use_external_actuators="true", lockstep_timeout_s=30.0, odom_rate_hz=0.0,
                   wait_for_subscribers=1, task="type: hover\nalt_m: 10\nstart: {on_ground: true}\n")
    assert g.spin_until(lambda: len(g.truth) >= 1)
    assert g.truth[0].t_ns == 0
    assert g.spin_until(lambda: g.node.sim.t_ns >= 30_000_000)  # no command yet: paced, not waiting
    assert g.truth[-1].on_ground and g.node.steps > 0
    hover = Simulator("quad_x_f450", {"type": "hover", "alt_m": 10}, seed=0).controls
    # the first answer is for a state the paced run has already passed: from then on it waits
    g.cmd.publish(ActuatorCommand(controls=[0.0] * 4, armed=False, t_ns=g.node.sim.t_ns,
                                  source=ActuatorCommand.SOURCE_MAVLINK, lockstep=True))
    assert g.spin_until(lambda: g.node._t_answered_ns is not None)
    for _ in range(20):
        t = g.node.sim.t_ns
        g.cmd.publish(ActuatorCommand(controls=[float(v) for v in hover], armed=True, t_ns=t,
                                      source=ActuatorCommand.SOURCE_MAVLINK, lockstep=True))
        assert g.spin_until(lambda t=t: g.node.sim.t_ns == t + 1_000_000), f"step after {t}"
    # no command for the newest state: it waits (only a command, or lockstep_timeout_s = 30 s, releases a step).
    # Not a short window: every state so far received, then 25 runs of the node's timer, and no step taken
    t, steps = g.node.sim.t_ns, g.node.steps
    assert g.spin_until(lambda: len(g.truth) == t // 1_000_000 + 1)
    ticks = count_ticks(g.node.timer)
    assert g.spin_until(lambda: ticks[0] >= 25)
    assert g.node.steps == steps and g.node.sim.t_ns == t
    assert [m.t_ns for m in g.truth] == [k * 1_000_000 for k in range(t // 1_000_000 + 1)]
    assert g.node.timeouts == 0


def test_a_command_with_the_wrong_channel_count_is_rejected_and_counted(make_graph) -> None:
    # lockstep_start 'wait': no step before the first valid command, so a rejected one must release none
    g = make_graph(mode="lockstep", use_external_actuators="true", lockstep_timeout_s=30.0, wait_for_subscribers=1,
                   lockstep_start="wait")
    assert g.spin_until(lambda: len(g.truth) >= 1)
    g.cmd.publish(ActuatorCommand(controls=[0.5, 0.5], armed=True, source=ActuatorCommand.SOURCE_EXTERNAL))
    assert g.spin_until(lambda: g.node.rejected_commands == 1)
    assert len(g.truth) == 1


def test_realtime_mode_is_paced_by_the_wall_clock(make_graph) -> None:
    g = make_graph(mode="realtime", odom_rate_hz=20.0, task="type: hover\nalt_m: 5\n", wait_for_subscribers=1)
    assert g.spin_until(lambda: len(g.truth) >= 1)  # started (discovery done)
    t0 = time.monotonic()
    sim0 = g.node.sim.t_ns / 1e9
    g.spin_until(lambda: time.monotonic() - t0 > 0.5, timeout=2.0)
    sim_s = g.node.sim.t_ns / 1e9 - sim0
    wall = time.monotonic() - t0
    n_sent = g.node.sim.step_index
    assert g.spin_until(lambda: len(g.truth) >= n_sent - 10)  # drain what was published
    assert 0.05 < sim_s < wall + 0.01  # never ahead of the wall clock
    # behind by more than max_lag_s (0.1 s) + a tick only with an overrun reported (a busy machine)
    assert sim_s > wall - 0.11 or g.node.overruns > 0
    assert [m.t_ns for m in g.truth] == [k * 1_000_000 for k in range(len(g.truth))]
    assert len(g.clock) == 0  # no /clock outside lockstep


def test_bad_parameters_are_refused_with_a_named_error(ros_context) -> None:
    ctx = ros_context  # a fresh context on a private domain, shut down by the fixture (test/conftest.py)
    with pytest.raises(DynamicsError, match="mode"):
        DynamicsNode(context=ctx, parameter_overrides=[Parameter("mode", value="fast")])
    with pytest.raises(DynamicsError, match="task"):
        DynamicsNode(context=ctx, parameter_overrides=[Parameter("task", value="type: loop")])
    node = DynamicsNode(context=ctx, parameter_overrides=[Parameter("mode", value="lockstep"),
                                                          Parameter("max_speed_factor", value=1.0)])
    res = node.set_parameters([Parameter("odom_rate_hz", value=5000.0)])
    assert not res[0].successful
    res = node.set_parameters([Parameter("odom_rate_hz", value=10.0)])
    assert res[0].successful and node.odom_rate_hz == 10.0
    node.destroy_node()


def test_vehicle_state_round_trip_and_odometry_frames() -> None:
    tb = simulate("quad_x_f450", {"type": "cruise", "alt_m": 10, "speed_mps": 4, "heading_deg": 90}, 3.0, seed=0)
    msg = truth_to_msg(tb, 2500)
    assert msg.header.frame_id == "ned" and msg.header.stamp.sec == 2 and msg.header.stamp.nanosec == 500_000_000
    back = truth_from_msg(msg)
    for name in TRUTH_FIELDS:
        np.testing.assert_array_equal(getattr(back, name)[0], getattr(tb, name)[2500], err_msg=name)
    odom = odometry_from_truth(tb, 2500)
    # flying east at 10 m: ENU x = east, z = up; FLU body x forward
    assert odom.pose.pose.position.x == pytest.approx(tb.pos_ned_m[2500, 1])
    assert odom.pose.pose.position.z == pytest.approx(10.0, abs=0.05)
    assert odom.twist.twist.linear.x == pytest.approx(4.0, abs=0.05)
    q = quat_ned_frd_to_enu_flu(tb.quat_wxyz[2500])
    o = odom.pose.pose.orientation
    np.testing.assert_allclose([o.w, o.x, o.y, o.z], q)
    # heading east in ENU is yaw 0
    assert abs(2 * np.arctan2(o.z, o.w)) < 0.05
    cmd = ActuatorCommand(controls=[0.1, 0.2], armed=True)
    with pytest.raises(DynamicsError, match="2 channels"):
        actuators_from_msg(cmd, 4)
