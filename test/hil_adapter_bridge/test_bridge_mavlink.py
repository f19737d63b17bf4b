"""MAVLink HIL end to end: dynamics (lockstep, 1 kHz) -> sensor nodes -> bridge_node -> the PX4 stand-in.

The physics runs at 1 kHz, the bridge sends HIL_SENSOR at 250 Hz (the 1 kHz chip content averaged)
and the stand-in (mavlink/standin.py, PX4's simulator_mavlink behaviour with its own 250 Hz loop and
scripted controls) answers when its outputs update; the bridge turns the answers into ActuatorCommand
(source MAVLINK, lockstep) and the dynamics, with ``lockstep_period_s`` 0.004, runs up to the next
HIL_SENSOR time and waits there for PX4's answer. Checked: HIL_SENSOR / HIL_GPS units, frames and
fields_updated, the lockstep held (no timeout: lockstep_timeout_s 60 s, so one is a lockstep fault, not
the machine's load; no state more than 4 ms past PX4's newest answer), the vehicle moved with the commands. A
second part drives the dynamics node's lockstep rule with hand-made commands.
Launch-free: own rclpy context on a private domain, all nodes on one SingleThreadedExecutor.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from ros_helpers import new_context

try:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import NavSatFix

    from hil_msgs.msg import ActuatorCommand, VehicleState
    HAVE_ROS = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_ROS = False
if HAVE_ROS:  # the project's modules import unguarded: a broken import fails, never skips
    from hil_adapter_bridge.nodes.bridge_node import BridgeNode
    from hil_dynamics.nodes.dynamics_node import DynamicsNode
    from hil_sensors.nodes.baro_node import BaroNode
    from hil_sensors.nodes.gnss_node import GnssNode
    from hil_sensors.nodes.imu_node import ImuNode
    from hil_sensors.nodes.mag_node import MagNode

from hil_adapter_bridge.mavlink import px4
from hil_adapter_bridge.mavlink.standin import Px4StandIn
from hil_sensors.models.config import find_chip_file

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(not HAVE_ROS, reason="rclpy or hil_msgs not importable (source scripts/env.sh)")]

STEPS = 600
THROTTLE = 0.9
HELD_NS = 100_000_000  # sim time run in lockstep after the paced start, at least


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    # the M8N with a hot start of 0 s, so the short run has fixes
    text = find_chip_file("ublox_m8n").read_text().replace("acquisition_time: {value: 1.0",
                                                           "acquisition_time: {value: 0.0")
    chip = tmp_path_factory.mktemp("chips") / "m8n_hot.yaml"
    chip.write_text(text)
    ctx = new_context()  # a private domain (test/ros_helpers.py)
    nodes = []
    px = None
    try:
        bridge = BridgeNode(context=ctx, parameter_overrides=[
            Parameter("mavlink_enabled", value=True), Parameter("mavlink_port", value=0),
            Parameter("mavlink_rate_hz", value=250.0), Parameter("status_period_s", value=0.0)])
        nodes.append(bridge)
        seed = [Parameter("seed", value=5), Parameter("use_sim_time", value=True)]
        nodes += [cls(context=ctx, parameter_overrides=seed) for cls in (ImuNode, MagNode, BaroNode)]
        nodes.append(GnssNode(context=ctx, parameter_overrides=seed + [Parameter("chip", value=str(chip))]))
        test = rclpy.create_node("bridge_mavlink_test", context=ctx)
        nodes.append(test)
        ex = SingleThreadedExecutor(context=ctx)
        for n in nodes:
            ex.add_node(n)
        truth: list[VehicleState] = []
        cmds: list[ActuatorCommand] = []
        sent_ns: dict[int, list[int]] = {id(truth): [], id(cmds): []}  # each message's source timestamp

        def keep(into: list):  # type: ignore[no-untyped-def]
            def cb(msg, info) -> None:  # type: ignore[no-untyped-def]
                into.append(msg)
                sent_ns[id(into)].append(info["source_timestamp"])
            return cb

        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000, reliability=ReliabilityPolicy.RELIABLE)
        test.create_subscription(VehicleState, "/hil/truth", keep(truth), deep)
        test.create_subscription(ActuatorCommand, "/hil/actuators", keep(cmds), deep)
        fixes: list[NavSatFix] = []
        test.create_subscription(NavSatFix, "/hil/gnss0/fix", fixes.append, deep)

        def spin_until(cond, timeout: float) -> bool:  # type: ignore[no-untyped-def]
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                if cond():
                    return True
                ex.spin_once(timeout_sec=0.002)
            return bool(cond())

        px = Px4StandIn(*bridge.server.address, controls=lambda p: [THROTTLE] * 4, arm_delay_s=0.1,
                        need_fix=False).start()
        assert spin_until(lambda: bridge.server.connected and bridge.server.heartbeat_seen, 5.0)
        # the dynamics starts once the four sensors, the bridge and the test listen to /hil/truth
        dyn = DynamicsNode(context=ctx, parameter_overrides=[
            Parameter("mode", value="lockstep"), Parameter("use_external_actuators", value="true"),
            Parameter("lockstep_period_s", value=0.004), Parameter("max_speed_factor", value=0.0),
            Parameter("lockstep_timeout_s", value=60.0),  # timeouts == 0 tests the lockstep, not the load
            Parameter("odom_rate_hz", value=0.0), Parameter("wait_for_subscribers", value=6),
            Parameter("task", value="type: hover\nalt_m: 10\nstart: {on_ground: true}\n")])
        paced_to_ns: list[int] = []  # where the paced start stood when the dynamics took PX4's first answer
        take = dyn.sub_cmd.callback

        def first_take(msg: ActuatorCommand) -> None:
            if not paced_to_ns:
                paced_to_ns.append(dyn.sim.t_ns)
            take(msg)

        dyn.sub_cmd.callback = first_take
        nodes.insert(0, dyn)
        ex.add_node(dyn)
        t_start = time.monotonic()
        def done() -> bool:
            return len(truth) >= STEPS and bool(paced_to_ns) and truth[-1].t_ns >= paced_to_ns[0] + HELD_NS

        assert spin_until(done, 120.0), (f"only {len(truth)} steps", bridge.mavlink.stats,
                                                                bridge.server.stats, px.answered, dyn.timeouts)
        wall = time.monotonic() - t_start
        yield dict(truth=truth, cmds=cmds, px=px, bridge=bridge, dyn=dyn, wall=wall, fixes=fixes,
                   truth_sent_ns=sent_ns[id(truth)], cmds_sent_ns=sent_ns[id(cmds)], paced_to_ns=paced_to_ns[0])
    finally:
        if px is not None:
            px.close()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def sensors(px):  # type: ignore[no-untyped-def]
    return [m for m in px.received if m.get_type() == "HIL_SENSOR"]


def test_hil_sensor_at_250_hz_and_answers_at_px4s_rate_hold_the_1khz_physics_in_lockstep(run):
    truth, cmds, px, dyn = run["truth"], run["cmds"], run["px"], run["dyn"]
    hs = sensors(px)
    assert dyn.timeouts == 0 and dyn.stale_commands == 0
    times = [m.time_usec for m in hs]
    assert times == sorted(set(times)) and {m.id for m in hs} == {0}
    assert times[0] > 0 and all(t % 4000 == 0 for t in times)  # on the 250 Hz grid of the physics steps
    assert [m.t_ns for m in truth[:3]] == [0, 1_000_000, 2_000_000]  # the physics at 1 kHz
    mav = [c for c in cmds if c.source == ActuatorCommand.SOURCE_MAVLINK]
    assert mav and all(c.lockstep for c in mav)
    assert {c.t_ns // 1000 for c in mav} <= set(times)  # every command answers a HIL_SENSOR
    first = next(i for i, c in enumerate(mav) if c.armed)
    assert first > 0 and all(max(c.controls) == 0.0 for c in mav[:first])  # disarmed boot: zero controls
    assert list(mav[-1].controls[:4]) == pytest.approx([THROTTLE] * 4)
    # the dynamics never ran more than one PX4 period past the step PX4 had answered: each state stepped
    # after the paced start is at most 4 ms past the newest answer published (source timestamp) before it
    answers = [(at, c.t_ns) for at, c in zip(run["cmds_sent_ns"], cmds, strict=True)
               if c.source == ActuatorCommand.SOURCE_MAVLINK]
    held = [(at, m.t_ns) for at, m in zip(run["truth_sent_ns"], truth, strict=True) if m.t_ns > run["paced_to_ns"]]
    assert len(held) >= HELD_NS // 1_000_000, (run["paced_to_ns"], len(held))
    ahead = []
    for at, t_ns in held:
        newest = max((a_ns for a_at, a_ns in answers if a_at < at), default=None)
        if newest is None or t_ns > newest + 4_000_000:
            ahead.append((t_ns, newest))
    assert not ahead, ahead[:5]


def test_hil_sensor_carries_px4_units_frames_and_complete_field_groups(run):
    hs = sensors(run["px"])
    assert all(m.fields_updated & 0x3F == 0x3F for m in hs[1:])  # accel + gyro every step (chip FIFO)
    first = hs[1]  # on the ground, before PX4 armed
    assert first.zacc == pytest.approx(-9.8, abs=0.3) and abs(first.xacc) < 0.3  # FRD: on the ground, z down
    assert np.linalg.norm([first.xgyro, first.ygyro, first.zgyro]) < 0.1  # rad/s
    mag = [m for m in hs if m.fields_updated & px4.FIELDS_MAG == px4.FIELDS_MAG]
    baro = [m for m in hs if m.fields_updated & px4.FIELDS_BARO == px4.FIELDS_BARO]
    sim_s = (hs[-1].time_usec - hs[0].time_usec) / 1e6
    # mag driver 50 Hz (its first samples come once the driver has configured the chip: up to ~0.2 s, 10
    # samples, at the start of this short run); baro driver 100 Hz cycles of which 3 in 4 give a pressure
    assert sim_s * 50 - 10 <= len(mag) <= sim_s * 50 + 2 and sim_s * 50 <= len(baro) <= sim_s * 75 + 2
    field_gauss = np.linalg.norm([mag[-1].xmag, mag[-1].ymag, mag[-1].zmag])
    assert 0.2 < field_gauss < 0.7  # the Earth's field in gauss, not tesla
    assert 850.0 < baro[-1].abs_pressure < 1100.0  # hPa
    assert -40.0 < baro[-1].temperature < 60.0
    assert baro[-1].pressure_alt == pytest.approx(px4.pressure_altitude_m(baro[-1].abs_pressure * 100.0), abs=0.01)


def test_hil_gps_carries_degE7_mm_and_cm_per_s(run):
    truth, fixes = run["truth"], run["fixes"]
    gps = [m for m in run["px"].received if m.get_type() == "HIL_GPS"]
    assert len(gps) >= 1  # 5 Hz, the first fix at t = 0 (hot-start file)
    g = gps[0]
    fix = next(f for f in fixes if f.header.stamp.sec * 1_000_000 + f.header.stamp.nanosec // 1000 == g.time_usec)
    assert g.fix_type == 3 and g.satellites_visible >= 4
    # the same fix as the GNSS node published, through the NAV-PVT bytes, in PX4's units
    assert abs(g.lat - fix.latitude * 1e7) <= 1 and abs(g.lon - fix.longitude * 1e7) <= 1  # degE7
    assert abs(g.alt - fix.altitude * 1e3) <= 1  # mm (geoid separation 0: MSL = ellipsoid)
    assert abs(g.lat - truth[0].lat_deg * 1e7) < 1e3  # within ~10 m of the truth: the receiver's error
    h_acc_cm = 100.0 * (2.0 * fix.position_covariance[0]) ** 0.5
    assert abs(g.eph - h_acc_cm) <= 1 and 0 < g.epv < 5000  # cm


def test_the_dynamics_moves_with_the_autopilots_commands(run):
    truth = run["truth"]
    z = [m.pos_ned_m[2] for m in truth]
    vz = truth[-1].vel_ned_mps[2]
    assert z[-1] < z[0] - 0.02 and vz < -0.3  # 0.9 throttle once armed: the quad climbs (NED z up is negative)


def test_the_dynamics_steps_by_which_step_a_command_answers():
    """1 kHz physics, lockstep_period 4 ms: before the first command it runs paced; a command stamped
    T lets it run to T + 4 ms and no further; a command for an older step releases nothing."""
    ctx = new_context()  # a private domain (test/ros_helpers.py)
    try:
        dyn = DynamicsNode(context=ctx, parameter_overrides=[
            Parameter("mode", value="lockstep"), Parameter("use_external_actuators", value="true"),
            Parameter("lockstep_period_s", value=0.004), Parameter("max_speed_factor", value=1.0),
            Parameter("lockstep_timeout_s", value=60.0), Parameter("odom_rate_hz", value=0.0),
            Parameter("task", value="type: hover\nalt_m: 10\nstart: {on_ground: true}\n")])
        node = rclpy.create_node("lockstep_rule_test", context=ctx)
        pub = node.create_publisher(ActuatorCommand, "/hil/actuators", 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(dyn)
        ex.add_node(node)

        def spin(cond, timeout: float = 10.0) -> bool:  # type: ignore[no-untyped-def]
            end = time.monotonic() + timeout
            while time.monotonic() < end and not cond():
                ex.spin_once(timeout_sec=0.005)
            return bool(cond())

        def command(t_ns: int) -> None:
            m = ActuatorCommand()
            m.t_ns, m.controls, m.source, m.armed, m.lockstep = t_ns, [0.0] * 4, ActuatorCommand.SOURCE_MAVLINK, False, True
            pub.publish(m)

        assert spin(lambda: pub.get_subscription_count() > 0)
        assert spin(lambda: dyn.sim.t_ns >= 20_000_000)  # paced before the autopilot's first answer
        t_first = dyn.sim.t_ns
        command(t_first)
        # released up to t_first + 4 ms and no further; the paced clock may already have passed t_first when
        # the command is taken (a loaded machine): then the answer releases nothing beyond where it stands
        assert spin(lambda: dyn.sim.t_ns >= t_first + 4_000_000)
        t_held = dyn.sim.t_ns
        spin(lambda: False, 0.3)
        assert dyn.sim.t_ns == t_held  # waits for the answer to the next HIL_SENSOR time
        command(t_first - 4_000_000)  # an answer to an older step: no step
        spin(lambda: dyn.stale_commands == 1)
        spin(lambda: False, 0.2)
        assert dyn.stale_commands == 1 and dyn.sim.t_ns == t_held
        command(t_held)
        assert spin(lambda: dyn.sim.t_ns == t_held + 4_000_000) and dyn.timeouts == 0
        node.destroy_node()
        dyn.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
