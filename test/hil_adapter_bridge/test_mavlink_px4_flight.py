"""PX4-faithful lockstep flight: the launch file's MAVLink preset graph against the PX4 stand-in.

The graph is config/launch/default.yaml with its ``mavlink_px4`` preset applied (dynamics at 250 Hz
in lockstep with an external autopilot, sensor nodes with the shipped chip files, so GNSS starts
without a fix for its 1 s acquisition, the bridge with MAVLink HIL at 250 Hz), built in one process
on a private domain. The stand-in (mavlink/standin.py: PX4's simulator_mavlink behaviour, its own
250 Hz control loop, disarmed boot, arming after a delay once it has a 3D fix) connects over TCP,
takes off, hovers, then flies a waypoint mission. Checked: it flew (hover held, every waypoint
reached, truth near the targets), the lockstep held (no timeout, with lockstep_timeout_s raised to
60 s so that a timeout is a lockstep fault and not the machine's load; each command answers the
HIL_SENSOR that moved PX4's clock), nothing crashed over the no-fix start, commands were ACKed.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import new_context

try:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from hil_adapter_bridge.nodes.bridge_node import BridgeNode
    from hil_dynamics.nodes.dynamics_node import DynamicsNode
    from hil_msgs.msg import ActuatorCommand, VehicleState
    from hil_sensors.nodes.baro_node import BaroNode
    from hil_sensors.nodes.gnss_node import GnssNode
    from hil_sensors.nodes.imu_node import ImuNode
    from hil_sensors.nodes.mag_node import MagNode
    HAVE_ROS = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_ROS = False

from hil_adapter_bridge.mavlink.preset import load_preset
from hil_adapter_bridge.mavlink.standin import Px4StandIn

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(not HAVE_ROS, reason="rclpy or hil_msgs not importable (source scripts/env.sh)")]

ROOT = Path(__file__).resolve().parents[2]
HOVER_ALT_M = 3.0
WAYPOINTS = [(5.0, 0.0, 3.0), (5.0, 4.0, 4.0), (0.0, 0.0, 3.0)]
WALL_BUDGET_S = float(os.environ.get("HIL_TEST_BUDGET_S", "400"))


def params(d: dict) -> list:
    return [Parameter(k, value=v) for k, v in d.items()]


@pytest.fixture(scope="module")
def flight():
    doc = load_preset(ROOT / "config" / "launch" / "default.yaml")
    by_name = {n["name"]: dict(n.get("parameters") or {}) for n in doc["nodes"]}
    ctx = new_context()  # a private domain (test/ros_helpers.py)
    nodes, px = [], None
    try:
        bridge_p = by_name["bridge"] | {"mavlink_port": 0, "status_period_s": 0.0}
        bridge = BridgeNode(context=ctx, parameter_overrides=params(bridge_p))
        nodes.append(bridge)
        for cls, name in ((ImuNode, "imu0"), (MagNode, "mag0"), (BaroNode, "baro0"), (GnssNode, "gnss0")):
            nodes.append(cls(context=ctx, parameter_overrides=params(by_name[name])))
        test = rclpy.create_node("px4_flight_test", context=ctx)
        nodes.append(test)
        truth: list[VehicleState] = []
        cmds: list[ActuatorCommand] = []
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000, reliability=ReliabilityPolicy.RELIABLE)
        test.create_subscription(VehicleState, "/hil/truth", truth.append, deep)
        test.create_subscription(ActuatorCommand, "/hil/actuators", cmds.append, deep)
        # the preset's 1 s timeout (test_mavlink_preset) raised to 60 s: timeouts == 0 then tests the lockstep
        # rule, not how loaded the machine is
        dyn_p = by_name["dynamics"] | {"odom_rate_hz": 0.0, "wait_for_subscribers": 6, "lockstep_timeout_s": 60.0}
        assert dyn_p["rate_hz"] == 250.0 and dyn_p["use_external_actuators"] == "true"
        dyn = DynamicsNode(context=ctx, parameter_overrides=params(dyn_p))
        nodes.insert(0, dyn)
        ex = SingleThreadedExecutor(context=ctx)
        for n in nodes:
            ex.add_node(n)
        px = Px4StandIn(*bridge.server.address, hover_alt_m=HOVER_ALT_M, hover_s=1.0, waypoints=WAYPOINTS,
                        arm_delay_s=1.0)
        px.keep_received = False
        px.start()
        t0 = time.monotonic()
        end = t0 + WALL_BUDGET_S
        next_log = t0
        while time.monotonic() < end and px.error is None:
            ex.spin_once(timeout_sec=0.01)
            if len(px.reached) == len(WAYPOINTS) + 1:
                break
            if os.environ.get("HIL_TEST_VERBOSE") and time.monotonic() > next_log:
                next_log += 1.0
                print(f"wall {time.monotonic() - t0:.0f} s: sim {dyn.sim.t_ns / 1e9:.2f} s, truth "
                      f"{truth[-1].pos_ned_m if truth else None}, est {px._est.pos_ned_m}, armed {px.armed}, "
                      f"fix {px.gps_fix}, reached {px.reached}, timeouts {dyn.timeouts} px clock {px.clock_usec} ans {dyn._t_answered_ns} "
                      f"last step {bridge.mavlink._last_step_ns} answered {px.answered} sids {px.sensor_ids}", flush=True)
        wall = time.monotonic() - t0
        yield dict(px=px, dyn=dyn, bridge=bridge, truth=truth, cmds=cmds, wall=wall)
    finally:
        if px is not None:
            px.close()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_the_standin_hovers_and_flies_the_mission_in_lockstep_without_timeouts(flight):
    px, dyn, truth = flight["px"], flight["dyn"], flight["truth"]
    sim_s = truth[-1].t_ns / 1e9
    print(f"flight: {sim_s:.1f} s sim in {flight['wall']:.1f} s wall, reached {px.reached}, "
          f"timeouts {dyn.timeouts}, stale {dyn.stale_commands}, answered {px.answered}")
    assert px.error is None
    assert [i for i, _ in px.reached] == [-1, 0, 1, 2], (px.reached, px.setpoint_ned(), px._est.pos_ned_m)
    assert dyn.timeouts == 0
    # the truth (not the stand-in's estimate) went where the mission said
    home = np.array(truth[0].pos_ned_m)
    for idx, t_us in px.reached[1:]:
        n, e, alt = WAYPOINTS[idx]
        at = min(truth, key=lambda m: abs(m.t_ns // 1000 - t_us))
        err = np.array(at.pos_ned_m) - home - np.array([n, e, -alt])
        assert np.linalg.norm(err) < 4.0, (idx, err)


def test_px4s_clock_and_answers_follow_its_own_rate(flight):
    px, cmds, bridge = flight["px"], flight["cmds"], flight["bridge"]
    mav = [c for c in cmds if c.source == ActuatorCommand.SOURCE_MAVLINK]
    assert mav and all(c.lockstep for c in mav)
    # disarmed (zero controls) until it armed, then armed; each answer stamped with a HIL_SENSOR time
    first_armed = next(i for i, c in enumerate(mav) if c.armed)
    assert first_armed > 0 and all(max(c.controls) == 0.0 for c in mav[:first_armed])
    stamps = [c.t_ns for c in mav]
    assert stamps == sorted(stamps) and stamps[0] > 0, stamps[:5]
    assert all(s % 4_000_000 == 0 for s in stamps), [s for s in stamps if s % 4_000_000][:5]
    assert px.sensor_ids.get(0, 0) >= len(mav) and bridge.mavlink.stats.steps == px.sensor_ids[0]
    # the stand-in asked for HIL_STATE_QUATERNION at 200 Hz and got an ACK, then the truth at that rate
    assert [(a.command, a.result) for a in px.acks] == [(511, 0)]
    sim_s = flight["truth"][-1].t_ns / 1e9
    assert px.counts.get("HIL_STATE_QUATERNION", 0) == pytest.approx(200 * sim_s, rel=0.05)


def test_a_start_without_gnss_fix_crashes_nothing(flight):
    px, bridge = flight["px"], flight["bridge"]
    assert bridge.mavlink.stats.gps_sent > 0 and px.gps_fix == 3
    assert px.armed_at_usec is not None and px.armed_at_usec >= 1_000_000  # the M8N's 1 s acquisition
    no_fix = [g for g in px.gps_log if g[1] < 2]
    assert no_fix and no_fix[0][0] < 1_000_000  # the first epochs had no fix: sent as a receiver does
    assert all(g[1] == 1 and (g[2], g[3], g[4]) == (0, 0, 0) and g[5] == 65535 for g in no_fix)
