"""autopilot_node, launch-free: the lockstep rule, its outputs, a closed-loop lockstep graph, determinism.

Every test runs on the ``ros_context`` fixture (a private DDS domain), with all nodes on one
SingleThreadedExecutor and bounded waits (spin until a condition or a deadline).

- The node alone against a scripted sensor publisher: it answers each /clock step once with
  ``t_ns`` = the step, ``lockstep``, SOURCE_EXTERNAL, controls in 0..1; it does not answer while a
  sample stamped before the step is incomplete (its label missing); it publishes the estimate,
  the status and the events.
- The lockstep graph (dynamics_node + the four sensor nodes + autopilot_node, airborne hover):
  it hovers on the sensor data within a measured bound, no step is answered late or incomplete;
  its /hil/actuators stream equals the offline runner's closed loop (hil_campaigns.closedloop.fly on
  the same campaign) and a second run of the graph.
"""

from __future__ import annotations

import math
import textwrap
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

try:
    import rclpy
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, Imu, MagneticField, NavSatFix, Temperature

    from hil_msgs.msg import ActuatorCommand, AutopilotEvent, EstimatorStatus, FaultLabel, GnssStatus
    HAVE_ROS = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_ROS = False
if HAVE_ROS:  # the project's modules import unguarded: a broken import fails, never skips
    from hil_autopilot.nodes.autopilot_node import AutopilotNode
    from hil_common.qos import QOS_COMMAND, QOS_RELIABLE
    from hil_common.stamps import stamp_from_ns
    from hil_dynamics.nodes.dynamics_node import DynamicsNode
    from hil_sensors.nodes.baro_node import BaroNode
    from hil_sensors.nodes.gnss_node import GnssNode
    from hil_sensors.nodes.imu_node import ImuNode
    from hil_sensors.nodes.mag_node import MagNode

from hil_autopilot.errors import AutopilotError
from hil_autopilot.models.params import load_params
from hil_autopilot.nodes.autopilot_node import load_airborne_start, load_mission, resolve_params
from hil_dynamics.models.sim import Simulator

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(not HAVE_ROS, reason="rclpy or hil_msgs not importable (source scripts/env.sh)")]

MS = 1_000_000
HOVER_MISSION = "- {kind: hold, pos_ned_m: [0.0, 0.0, -10.0], duration_s: -1.0, yaw_rad: 0.0}\n"
START = "{pos_ned_m: [0.0, 0.0, -10.0], vel_ned_mps: [0.0, 0.0, 0.0], quat_wxyz: [1.0, 0.0, 0.0, 0.0]}"
TASK = {"type": "hover", "alt_m": 10}
SEEDS = {"imu0": 11, "mag0": 12, "baro0": 13, "gnss0": 14}
CHIPS = {"imu0": "icm20689", "mag0": "ist8310", "baro0": "ms5611", "gnss0": "ublox_m8n"}


def spin_until(ex: Any, cond: Callable[[], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        ex.spin_once(timeout_sec=0.01)
    return cond()


# ---------------------------------------------------------------------- parameter parsing
def test_mission_and_airborne_start_parse_and_bad_fields_are_named():
    items = load_mission(HOVER_MISSION + "- {kind: goto, pos_ned_m: [5, 0, -10], speed_mps: 2}\n"
                         "- {kind: hold, pos_ned_m: [null, null, -12], duration_s: 3}\n")
    assert [it.kind for it in items] == ["hold", "goto", "hold"]
    assert items[1].pos_ned_m == (5.0, 0.0, -10.0) and items[1].speed_mps == 2.0
    assert math.isnan(items[2].pos_ned_m[0]) and items[2].duration_s == 3.0
    with pytest.raises(AutopilotError, match=r"'mission': mission\[0\]: a goto needs pos_ned_m"):
        load_mission("- {kind: goto, pos_ned_m: [5, null, -10]}")
    assert load_mission("") == []
    with pytest.raises(AutopilotError, match=r"^parameter 'mission':1: field 'mission\[0\]\.speed': unknown key 'speed'; "
                                             r"allowed"):
        load_mission("- {kind: hold, speed: 3}")
    with pytest.raises(AutopilotError, match=r"'mission\[0\]\.pos_ned_m': must be a list of 3"):
        load_mission("- {kind: hold, pos_ned_m: [1, 2]}")
    with pytest.raises(AutopilotError, match=r"^parameter 'mission':3: field 'mission\[1\]\.duration_s': must be a "
                                             r"number, got 'x'"):
        load_mission("mission:\n  - {kind: hold}\n  - {kind: hold, duration_s: x}\n")
    assert load_mission("- {kind: hold, duration_s: 1e-3}")[0].duration_s == 0.001
    st = load_airborne_start(START, 4)
    assert st is not None and st.pos_ned_m == (0.0, 0.0, -10.0) and st.controls is None
    assert load_airborne_start("", 4) is None
    with pytest.raises(AutopilotError, match=r"airborne_start.controls': must be a list of 4"):
        load_airborne_start("{pos_ned_m: [0, 0, -10], controls: [0.4, 0.4]}", 4)
    with pytest.raises(AutopilotError, match=r"airborne_start.speed': unknown key"):
        load_airborne_start("{pos_ned_m: [0, 0, -10], speed: 1}", 4)
    assert resolve_params("quad_x_f450").name == "quad_x_f450.yaml"
    with pytest.raises(AutopilotError, match=r"^parameter 'params': no autopilot parameter file 'nope'; allowed: hexa_x, "
                                             r"quad_x_f450 \(config/autopilot\)"):
        resolve_params("nope")


def test_a_bad_parameter_refuses_to_build_the_node(ros_context):
    with pytest.raises(AutopilotError, match=r"mission\[0\]\.kind.*unknown; allowed"):
        AutopilotNode(context=ros_context, parameter_overrides=[Parameter("mission", value="- {kind: loop}")])
    with pytest.raises(AutopilotError, match="instance names must be unique"):
        AutopilotNode(context=ros_context, parameter_overrides=[Parameter("mags", value=["imu0"])])
    with pytest.raises(AutopilotError, match=r"parameter 'imus': 4 instances .*; allowed 1 to 3"):
        AutopilotNode(context=ros_context, parameter_overrides=[Parameter("imus", value=["a", "b", "c", "d"])])
    with pytest.raises(AutopilotError, match=r"parameter 'params': no autopilot parameter file 'fixed_wing'"):
        AutopilotNode(context=ros_context, parameter_overrides=[Parameter("params", value="fixed_wing")])


# ---------------------------------------------------------------------- the node alone
class Script:
    """A scripted sensor set for a vehicle hovering still at 10 m above the autopilot's home, and a
    /clock; records what the autopilot publishes."""

    def __init__(self, ctx: Any, imus: tuple[str, ...] = ("imu0",)) -> None:
        self.node = rclpy.create_node("script", context=ctx)
        n, q = self.node, QOS_RELIABLE
        self.imus = imus
        self.pub_imu = {name: n.create_publisher(Imu, f"/hil/{name}/imu", q) for name in imus}
        self.pub = {
            "mag": n.create_publisher(MagneticField, "/hil/mag0/mag", q),
            "pressure": n.create_publisher(FluidPressure, "/hil/baro0/pressure", q),
            "temp": n.create_publisher(Temperature, "/hil/baro0/temperature", q),
            "fix": n.create_publisher(NavSatFix, "/hil/gnss0/fix", q),
            "vel": n.create_publisher(TwistWithCovarianceStamped, "/hil/gnss0/vel", q),
            "status": n.create_publisher(GnssStatus, "/hil/gnss0/status", q),
        }
        self.label = {s: n.create_publisher(FaultLabel, f"/hil/{s}/label", q) for s in (*imus, "mag0", "baro0", "gnss0")}
        self.clock = n.create_publisher(Clock, "/clock", QOS_COMMAND)
        self.cmds: list[ActuatorCommand] = []
        self.est: list[Odometry] = []
        self.status: list[EstimatorStatus] = []
        self.events: list[AutopilotEvent] = []
        n.create_subscription(ActuatorCommand, "/hil/actuators", self.cmds.append, QOS_COMMAND)
        n.create_subscription(Odometry, "/hil/dut/estimate", self.est.append, QOS_COMMAND)
        n.create_subscription(EstimatorStatus, "/hil/dut/status", self.status.append, QOS_RELIABLE)
        n.create_subscription(AutopilotEvent, "/hil/dut/events", self.events.append, QOS_RELIABLE)
        self.home = load_params(resolve_params("quad_x_f450")).home
        self.rng = np.random.default_rng(5)

    def _stamped(self, msg: Any, t: int) -> Any:
        msg.header.stamp = stamp_from_ns(t)
        return msg

    def samples(self, t: int, *, imu_label: bool = True) -> None:
        """Every sensor sample of the default grids stamped ``t`` (data first, label last)."""
        for name in self.imus:
            m = Imu()  # a still IMU with a little white noise (a constant one is flagged as stuck)
            g, a = self.rng.normal(0.0, 0.003, 3), self.rng.normal(0.0, 0.03, 3)
            m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(v) for v in g)
            m.linear_acceleration.x, m.linear_acceleration.y = float(a[0]), float(a[1])
            m.linear_acceleration.z = 9.806 + float(a[2])
            self.pub_imu[name].publish(self._stamped(m, t))
            if imu_label or name != "imu0":
                self.label[name].publish(self._stamped(FaultLabel(t_ns=t), t))
        if t % (20 * MS) == 0:  # mag 50 Hz: Zurich field, body aligned with NED, FLU [T]
            mm = MagneticField()
            mm.magnetic_field.x, mm.magnetic_field.y, mm.magnetic_field.z = 2.16e-5, -1.34e-6, -4.23e-5
            self.pub["mag"].publish(self._stamped(mm, t))
            self.label["mag0"].publish(self._stamped(FaultLabel(t_ns=t), t))
        if t % (10 * MS) == 0:  # baro 100 Hz
            self.pub["pressure"].publish(self._stamped(FluidPressure(fluid_pressure=95400.0), t))
            self.pub["temp"].publish(self._stamped(Temperature(temperature=20.0), t))
            self.label["baro0"].publish(self._stamped(FaultLabel(t_ns=t), t))
        if t % (200 * MS) == 0:  # GNSS 5 Hz, 3D fix at home + 10 m
            h = self.home
            self.pub["fix"].publish(self._stamped(NavSatFix(latitude=h.lat_deg, longitude=h.lon_deg,
                                                            altitude=h.alt_m + 10.0), t))
            self.pub["vel"].publish(self._stamped(TwistWithCovarianceStamped(), t))
            self.pub["status"].publish(self._stamped(GnssStatus(t_ns=t, fix_type=3, satellites_used=12, h_acc_m=0.6,
                                                                v_acc_m=0.9, s_acc_mps=0.2), t))
            self.label["gnss0"].publish(self._stamped(FaultLabel(t_ns=t), t))

    def imu_label(self, t: int) -> None:
        self.label["imu0"].publish(self._stamped(FaultLabel(t_ns=t), t))

    def tick(self, t: int) -> None:
        self.clock.publish(Clock(clock=stamp_from_ns(t)))


def test_the_node_answers_each_step_once_only_after_the_samples_before_it(ros_context):
    ap = AutopilotNode(context=ros_context, parameter_overrides=[
        Parameter("airborne_start", value=START), Parameter("mission", value=HOVER_MISSION)])
    sc = Script(ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(ap)
    ex.add_node(sc.node)
    try:
        assert spin_until(ex, lambda: sc.clock.get_subscription_count() >= 1 and
                          sc.label["imu0"].get_subscription_count() >= 1, 10.0)
        n_steps, hold_step = 600, 303  # neither 303 nor 302 sent early
        for k in range(n_steps):
            t = k * MS
            if k > 0 and (k - 1) % 7:
                sc.samples(t - MS, imu_label=k != hold_step)
            if k % 7 == 0:
                sc.samples(t)  # a quick sensor: samples at t already in (they wait for the next period)
            sc.tick(t)
            if k == hold_step:  # the IMU sample before this step has no label yet: no answer
                imu0 = next(s for s in ap.inputs if s.name == "imu0")

                def all_else_in(t: int = t, imu0: Any = imu0) -> bool:
                    """The step's /clock, the other sensors' samples and imu0's data are in the node."""
                    return (ap._pending == t and "imu" in imu0.parts.get(t - MS, {}) and
                            all(s.complete_before(t, ap._t_boot) for s in ap.inputs if s is not imu0))

                assert spin_until(ex, all_else_in, 5.0), "the step's other parts did not arrive"
                assert ap.steps_answered == k and ap._pending == t, \
                    "answered a step before the IMU sample stamped before it was complete"
                sc.imu_label(t - MS)
            assert spin_until(ex, lambda k=k: len(sc.cmds) > k, 5.0), f"step {k} not answered"
        assert spin_until(ex, lambda: len(sc.status) >= 1 and len(sc.events) >= 1, 2.0)
    finally:
        ex.shutdown()
        for n in (ap, sc.node):
            n.destroy_node()
    t_ns = [c.t_ns for c in sc.cmds]
    assert t_ns == [k * MS for k in range(n_steps)]  # every step once, in order, t_ns = the step answered
    assert all(c.lockstep and c.source == ActuatorCommand.SOURCE_EXTERNAL and c.armed for c in sc.cmds)
    u = np.array([c.controls for c in sc.cmds])
    assert u.shape == (n_steps, 4) and np.all((u >= 0.0) & (u <= 1.0))
    assert np.all(u[:4] == pytest.approx(0.39))  # first period: the hover throttle of the parameter file
    assert 0.25 < float(u[-100:].mean()) < 0.55  # still hovering on still sensors: near the hover throttle
    # the command changes only at the control periods (every 4th step at 250 Hz)
    changes = [k for k in range(1, n_steps) if not np.array_equal(u[k], u[k - 1])]
    assert changes and all(k % 4 == 0 for k in changes)
    assert ap.periods == (n_steps - 1) // 4 and ap.late_samples == 0 and ap.incomplete_steps == 0
    assert ap.skipped_steps == 0
    # estimate: 50 Hz of 250 Hz periods, map ENU -> base_link, near the still hover at 10 m
    assert len(sc.est) == math.ceil(ap.periods / 5)
    e = sc.est[-1]
    assert e.header.frame_id == "map" and e.child_frame_id == "base_link"
    o = e.pose.pose.orientation  # facing north (NED yaw 0) is ENU yaw +90 deg: (0, 0, s, s), s = sqrt(1/2)
    assert abs(e.pose.pose.position.z - 10.0) < 1.0
    assert [o.x, o.y, o.z, o.w] == pytest.approx([0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)], abs=0.02)
    assert len(sc.status) == len(sc.est) and sc.status[-1].mode == "mission" and sc.status[-1].armed
    assert sc.events[0].kind == "armed"


def test_two_imus_give_one_status_per_estimator_instance_each_status_period(ros_context):
    ap = AutopilotNode(context=ros_context, parameter_overrides=[
        Parameter("imus", value=["imu0", "imu1"]), Parameter("airborne_start", value=START),
        Parameter("status_rate_hz", value=25.0)])
    sc = Script(ros_context, imus=("imu0", "imu1"))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(ap)
    ex.add_node(sc.node)
    try:
        assert spin_until(ex, lambda: sc.clock.get_subscription_count() >= 1 and
                          sc.label["imu1"].get_subscription_count() >= 1, 10.0)
        for k in range(201):
            if k > 0:
                sc.samples((k - 1) * MS)
            sc.tick(k * MS)
            assert spin_until(ex, lambda k=k: len(sc.cmds) > k, 5.0), f"step {k} not answered"
        assert spin_until(ex, lambda: len(sc.status) >= 10, 2.0)
    finally:
        ex.shutdown()
        for n in (ap, sc.node):
            n.destroy_node()
    assert ap.periods == 50 and ap.late_samples == 0 and ap.incomplete_steps == 0
    # 25 Hz of 250 Hz: every 10th period, instances 0 and 1, the same selected instance in both
    assert [m.instance for m in sc.status] == [0, 1] * 5
    assert [m.t_ns for m in sc.status[::2]] == [(4 + 40 * j) * MS for j in range(5)]
    assert all(m.selected == sc.status[0].selected for m in sc.status)


# ---------------------------------------------------------------------- the lockstep graph
def run_graph(ctx: Any, duration_s: float, wall_s: float = 240.0) -> dict[str, Any]:
    sim = Simulator("quad_x_f450", TASK, rate_hz=1000.0, seed=1)
    trim = [float(x) for x in sim.controls]
    start = START[:-1] + f", controls: {trim}}}"
    dyn = DynamicsNode(context=ctx, parameter_overrides=[
        Parameter("mode", value="lockstep"), Parameter("use_external_actuators", value="true"),
        Parameter("lockstep_start", value="wait"),
        Parameter("task", value="type: hover\nalt_m: 10\n"), Parameter("seed", value=1),
        Parameter("lockstep_timeout_s", value=30.0), Parameter("wait_for_subscribers", value=4),
        Parameter("duration_s", value=duration_s), Parameter("odom_rate_hz", value=50.0)])
    sensors = [cls(context=ctx, parameter_overrides=[Parameter("instance", value=name),
                                                     Parameter("chip", value=CHIPS[name]),
                                                     Parameter("seed", value=SEEDS[name])])
               for cls, name in ((ImuNode, "imu0"), (MagNode, "mag0"), (BaroNode, "baro0"), (GnssNode, "gnss0"))]
    # the watchdog at its maximum: a slow machine must not answer a step before its samples (the
    # tests assert incomplete == 0, which a 2 s wall timeout would make depend on the machine's load)
    ap = AutopilotNode(context=ctx, parameter_overrides=[
        Parameter("airborne_start", value=start), Parameter("mission", value=HOVER_MISSION),
        Parameter("sample_timeout_s", value=60.0)])
    probe = rclpy.create_node("probe", context=ctx)
    cmds: list[ActuatorCommand] = []
    odom: list[Odometry] = []
    probe.create_subscription(ActuatorCommand, "/hil/actuators", cmds.append, QOS_COMMAND)
    probe.create_subscription(Odometry, "/hil/odom", odom.append, QOS_COMMAND)
    nodes = [ap, *sensors, probe, dyn]
    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    end_ns = int(round(duration_s * 1e9))
    try:
        t0 = time.monotonic()
        done = spin_until(ex, lambda: dyn.sim.t_ns >= end_ns, wall_s)
        wall = time.monotonic() - t0
        spin_until(ex, lambda: len(cmds) >= end_ns // MS, 2.0)
    finally:
        ex.shutdown()
        for n in nodes:
            n.destroy_node()
    assert done, f"graph reached {dyn.sim.t_ns / 1e9:.3f} s of {duration_s} s in {wall_s} s"
    return {"cmds": cmds, "odom": odom, "wall_s": wall, "timeouts": dyn.timeouts, "late": ap.late_samples,
            "incomplete": ap.incomplete_steps, "skipped": ap.skipped_steps, "steps": ap.steps_answered,
            "trim": trim}


def runner_commands(duration_s: float) -> np.ndarray:
    """The commands per physics step of the offline runner's closed loop (hil_campaigns.closedloop.fly) on
    the graph's campaign: the same vehicle, task, home, epoch, chips and the sensor nodes' seeds."""
    from hil_campaigns.campaign import parse_campaign
    from hil_campaigns.closedloop import fly
    from hil_campaigns.runner.models import sensor_model, sim_kwargs

    c = parse_campaign(textwrap.dedent(f"""\
        name: graph_twin
        seed: 1
        duration_s: {duration_s}
        start_epoch: "2026-01-01T00:00:00Z"
        vehicle: quad_x_f450
        task: {{type: hover, alt_m: 10}}
        sensors: {{imu0: {{chip: icm20689}}, mag0: {{chip: ist8310}}, baro0: {{chip: ms5611}},
                  gnss0: {{chip: ublox_m8n}}}}
        dut: {{twin: false}}
        """))

    def factory(name: str):  # noqa: ANN202
        model = sensor_model(name, c.sensors[name], c.faults, None)
        return model, np.random.default_rng(SEEDS[name]), int(round(1e9 / float(model.rate_hz)))

    flight = fly(c, c.dut, sim_kwargs(c), factory)
    cmds = np.array(flight.log.cmd_controls).astype(np.float32)  # as ActuatorCommand carries them
    n = int(round(duration_s * 1000))
    out = np.empty((n, cmds.shape[1]))
    out[:4] = Simulator("quad_x_f450", TASK, rate_hz=1000.0, seed=1).controls.astype(np.float32)
    for j in range(1, n // 4):  # the command of the period ending at 4j ms applies from step 4j on
        out[4 * j:4 * j + 4] = cmds[j - 1]
    return out


def test_the_lockstep_graph_hovers_closed_loop_with_the_offline_loop_s_commands(ros_context):
    g = run_graph(ros_context, 3.0)
    assert g["timeouts"] == 0 and g["late"] == 0 and g["incomplete"] == 0 and g["skipped"] == 0
    t = [c.t_ns for c in g["cmds"]]
    assert t == sorted(set(t)) and t[0] == 0 and len(t) >= 3000
    pos = np.array([[o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z] for o in g["odom"]])
    err = np.linalg.norm(pos - np.array([0.0, 0.0, 10.0]), axis=1)
    print(f"graph: 3.0 sim s in {g['wall_s']:.1f} wall s (RTF {3.0 / g['wall_s']:.2f}), hover error max "
          f"{err.max():.3f} m")
    u_graph = np.array([c.controls for c in g["cmds"]], dtype=float)[:3000]
    # what `hil run` flies offline (hil_campaigns.closedloop.fly, the runner's loop) is the same flight
    u_run = runner_commands(3.0)
    assert u_graph.shape == u_run.shape
    first = np.flatnonzero(np.any(u_graph != u_run, axis=1))
    assert first.size == 0, f"graph and hil run's closed loop differ from step {first[0]}"
    # measured: 1.37 m after 3 s, 0.23 m in height (the offline loop flies the same: the DUT holds its
    # estimate, which the GNSS error moves); the tilt stays small
    assert len(pos) >= 140 and float(err.max()) < 2.0, f"hover error {err.max():.3f} m"
    assert float(np.abs(pos[:, 2] - 10.0).max()) < 0.5
    tilt = [math.degrees(2 * math.asin(min(1.0, math.hypot(qx, qy)))) for qx, qy in
            ((o.pose.pose.orientation.x, o.pose.pose.orientation.y) for o in g["odom"])]
    assert max(tilt) < 10.0, f"tilt {max(tilt):.1f} deg"


def test_two_runs_of_the_graph_give_identical_actuator_streams(ros_context):
    a = run_graph(ros_context, 1.0)
    b = run_graph(ros_context, 1.0)
    for g in (a, b):
        assert g["timeouts"] == 0 and g["late"] == 0 and g["incomplete"] == 0 and g["skipped"] == 0
    ua = [(c.t_ns, tuple(c.controls), c.armed) for c in a["cmds"]]
    ub = [(c.t_ns, tuple(c.controls), c.armed) for c in b["cmds"]]
    assert len(ua) >= 1000 and ua == ub
