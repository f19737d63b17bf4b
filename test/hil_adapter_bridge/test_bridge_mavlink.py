"""MAVLink HIL end to end: dynamics (lockstep) -> sensor nodes -> bridge_node -> a scripted PX4 stand-in.

The stand-in (pymavlink TCP client, as PX4 SITL's simulator_mavlink) connects, checks HIL_SENSOR /
HIL_GPS units, frames and fields_updated, and answers every HIL_SENSOR id 0 with actuator controls;
the bridge turns them into ActuatorCommand (source MAVLINK, lockstep) and the dynamics steps on each.
Launch-free: own rclpy context on a private domain, all nodes on one SingleThreadedExecutor.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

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

DOMAIN = 201 + (os.getpid() + 11) % 30
STEPS = 120
THROTTLE = 0.9


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    # the M8N with a hot start of 0 s, so the short run has fixes
    text = find_chip_file("ublox_m8n").read_text().replace("acquisition_time: {value: 1.0",
                                                           "acquisition_time: {value: 0.0")
    chip = tmp_path_factory.mktemp("chips") / "m8n_hot.yaml"
    chip.write_text(text)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    nodes = []
    px = None
    try:
        bridge = BridgeNode(context=ctx, parameter_overrides=[
            Parameter("mavlink_enabled", value=True), Parameter("mavlink_port", value=0),
            Parameter("status_period_s", value=0.0)])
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
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000, reliability=ReliabilityPolicy.RELIABLE)
        test.create_subscription(VehicleState, "/hil/truth", truth.append, deep)
        test.create_subscription(ActuatorCommand, "/hil/actuators", cmds.append, deep)
        fixes: list[NavSatFix] = []
        test.create_subscription(NavSatFix, "/hil/gnss0/fix", fixes.append, deep)

        def spin_until(cond, timeout: float) -> bool:  # type: ignore[no-untyped-def]
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                if cond():
                    return True
                ex.spin_once(timeout_sec=0.002)
                px.poll(0.0) if px is not None else None
            return bool(cond())

        px = Px4StandIn(*bridge.server.address, controls=lambda m: [THROTTLE] * 4)
        assert spin_until(lambda: bridge.server.connected and bridge.server.heartbeat_seen, 5.0)
        # the dynamics starts once the four sensors, the bridge and the test listen to /hil/truth
        dyn = DynamicsNode(context=ctx, parameter_overrides=[
            Parameter("mode", value="lockstep"), Parameter("use_external_actuators", value="true"),
            Parameter("lockstep_timeout_s", value=30.0), Parameter("odom_rate_hz", value=0.0),
            Parameter("wait_for_subscribers", value=6)])
        nodes.insert(0, dyn)
        ex.add_node(dyn)
        t_start = time.monotonic()
        assert spin_until(lambda: len(truth) >= STEPS, 40.0), (f"only {len(truth)} steps", bridge.mavlink.stats,
                                                               bridge.server.stats, px.answered, dyn.timeouts)
        wall = time.monotonic() - t_start
        yield dict(truth=truth, cmds=cmds, px=px, bridge=bridge, dyn=dyn, wall=wall, fixes=fixes)
    finally:
        if px is not None:
            px.close()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def sensors(px):  # type: ignore[no-untyped-def]
    return [m for m in px.received if m.get_type() == "HIL_SENSOR"]


def test_every_step_is_one_hil_sensor_answered_by_one_lockstep_command(run):
    truth, cmds, px, dyn = run["truth"], run["cmds"], run["px"], run["dyn"]
    hs = sensors(px)
    assert len(hs) >= STEPS - 1 and dyn.timeouts == 0
    times = [m.time_usec for m in hs]
    assert times == sorted(set(times)) and {m.id for m in hs} == {0}
    assert times[:3] == [0, 1000, 2000]  # IMU at 1 kHz on the sim grid, stamped with the sample time
    mav = [c for c in cmds if c.source == ActuatorCommand.SOURCE_MAVLINK]
    assert mav and all(c.lockstep and c.armed for c in mav)
    assert list(mav[-1].controls[:4]) == pytest.approx([THROTTLE] * 4)
    assert [m.t_ns for m in truth[:3]] == [0, 1_000_000, 2_000_000]


def test_hil_sensor_carries_px4_units_frames_and_complete_field_groups(run):
    hs = sensors(run["px"])
    assert all(m.fields_updated & 0x3F == 0x3F for m in hs[1:])  # accel + gyro every step (chip FIFO)
    first = hs[1]
    assert first.zacc == pytest.approx(-9.8, abs=0.3) and abs(first.xacc) < 0.3  # FRD: on the ground, z down
    assert np.linalg.norm([first.xgyro, first.ygyro, first.zgyro]) < 0.1  # rad/s
    mag = [m for m in hs if m.fields_updated & px4.FIELDS_MAG == px4.FIELDS_MAG]
    baro = [m for m in hs if m.fields_updated & px4.FIELDS_BARO == px4.FIELDS_BARO]
    assert len(mag) >= STEPS / 20 - 3 and len(baro) >= STEPS / 10 * 3 / 4 - 4
    field_gauss = np.linalg.norm([mag[-1].xmag, mag[-1].ymag, mag[-1].zmag])
    assert 0.2 < field_gauss < 0.7  # the Earth's field in gauss, not tesla
    assert 850.0 < baro[-1].abs_pressure < 1100.0  # hPa
    assert -40.0 < baro[-1].temperature < 60.0
    assert baro[-1].pressure_alt == pytest.approx(px4.pressure_altitude_m(baro[-1].abs_pressure * 100.0), abs=0.01)


def test_hil_gps_carries_degE7_mm_and_cm_per_s(run):
    truth, fixes = run["truth"], run["fixes"]
    gps = [m for m in run["px"].received if m.get_type() == "HIL_GPS"]
    assert len(gps) >= 1  # 10 Hz, the first fix at t = 0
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
    assert z[-1] < z[0] - 0.02 and vz < -0.3  # 0.9 throttle: the quad climbs (NED z up is negative)
