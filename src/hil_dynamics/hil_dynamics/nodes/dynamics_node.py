"""dynamics_node: the vehicle truth on the ROS graph, a thin shell over ``hil_dynamics.models.sim.Simulator``.

Publishes ``/hil/truth`` (hil_msgs/VehicleState, every physics step, reliable depth 100), ``/hil/odom``
(nav_msgs/Odometry) and ``/tf`` (map -> base_link, when tf2_msgs is installed) at ``odom_rate_hz``, and
``/clock`` in lockstep mode; subscribes ``/hil/actuators`` (hil_msgs/ActuatorCommand).

Modes:
- ``realtime``: a wall-clock timer (``tick_hz``) runs the physics steps that are due; a tick that
  falls more than ``max_lag_s`` behind drops the backlog and counts an overrun (logged, throttled).
- ``lockstep``: the node is the clock master (/clock = the sim time of the last published state).
  With the built-in controller it steps at ``max_speed_factor`` times real time (0: as fast as
  possible, yielding to the executor every tick; subscribers that cannot keep up then miss states:
  reliable depth 100 keeps only the newest). With an external autopilot (PX4-style lockstep, the
  rule of PX4's gazebo-classic bridge): until the autopilot's first command the vehicle steps
  paced by ``max_speed_factor`` with zero controls, disarmed (PX4 boots on the ground and answers
  only once its modules run). From the first command on, a command *answers* the step whose time
  it carries (``ActuatorCommand.t_ns`` = PX4's lockstep clock = the ``time_usec`` of the HIL_SENSOR
  it has processed; a command without the lockstep flag answers the newest state). The dynamics
  may run at most ``lockstep_period_s`` of sim time (at least one physics step) past the newest
  answered step, then waits: with PX4 (HIL_SENSOR and control loop at 250 Hz, period 0.004 s) it
  stops at each HIL_SENSOR time until PX4's answer to it arrives, and that answer is applied from
  that step on; steps between HIL_SENSORs (1 kHz physics) run with the latest command. A command
  for an older step (PX4 answered twice, or late) updates the controls but releases no step. After
  ``lockstep_timeout_s`` of waiting one step is taken with the last command and counted as a
  timeout (logged).
``wait_for_subscribers`` holds the start until that many /hil/truth subscriptions are matched.
Recorder flow control (lockstep): with ``recorder_progress`` (the recorder's ``~/progress`` topic,
e.g. ``/recorder/progress``: the newest /hil/truth time it has written, -1 when ready) the dynamics
does not start before the recorder is ready (it waits, saying so every ``recorder_timeout_s``) and
never runs more than ``recorder_lead_s`` of sim time past what it has written, so a recorder that
falls behind slows the simulation instead of losing samples. Once started, if no progress comes for
``recorder_timeout_s`` of wall time (the recorder died) one lead is stepped anyway and counted
(``recorder_timeouts``, logged).
External commands: ``use_external_actuators`` = ``auto`` (the first command from a source other
than INTERNAL takes over for good), ``true`` (from the start) or ``false`` (ignored).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Int64

from hil_common.qos import QOS_COMMAND, QOS_LATCHED, QOS_RELIABLE
from hil_common.rosenv import run_node
from hil_dynamics.conversions import (
    actuators_from_msg,
    odometry_from_truth,
    stamp_from_ns,
    transform_from_truth,
    truth_to_msg,
)
from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.sim import DEFAULT_HOME_LLA, RATE_RANGE_HZ, Simulator
from hil_dynamics.models.state import TruthBatch
from hil_msgs.msg import ActuatorCommand, VehicleState

try:  # tf2_msgs is not in every install (the PyPI wheel set has none)
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the installation
    TFMessage = None

__all__ = ["DynamicsNode", "main"]

MODES = ("realtime", "lockstep")
EXTERNAL = ("auto", "true", "false")


def _read_yaml_param(value: str, name: str) -> Any:
    """A parameter holding YAML text or the path of a YAML file ('' = none)."""
    if not value.strip():
        return None
    path = Path(value)
    text = value
    if "\n" not in value and path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise DynamicsError(f"parameter '{name}': file {value!r} not found")
        text = path.read_text()
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise DynamicsError(f"parameter '{name}': not valid YAML: {exc}") from None


class DynamicsNode(Node):
    """Parameters in, ``Simulator`` stepping, VehicleState / Odometry / TF / Clock out."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("dynamics", **kwargs)
        ro = {"read_only": True}
        self.declare_parameter("vehicle", "quad_x_f450", ParameterDescriptor(
            description="airframe: a name in config/vehicles (quad_x_f450, hexa_x, fixed_wing, rover, boat) "
                        "or a path to a YAML file", **ro))
        self.declare_parameter("home_lat_deg", DEFAULT_HOME_LLA[0], ParameterDescriptor(
            description="home latitude, WGS84 [deg], (-90, 90)",
            floating_point_range=[FloatingPointRange(from_value=-89.9, to_value=89.9)], **ro))
        self.declare_parameter("home_lon_deg", DEFAULT_HOME_LLA[1], ParameterDescriptor(
            description="home longitude, WGS84 [deg], [-180, 180]",
            floating_point_range=[FloatingPointRange(from_value=-180.0, to_value=180.0)], **ro))
        self.declare_parameter("home_alt_m", DEFAULT_HOME_LLA[2], ParameterDescriptor(
            description="home height above the WGS84 ellipsoid [m] (ground / water level)",
            floating_point_range=[FloatingPointRange(from_value=-400.0, to_value=9000.0)], **ro))
        self.declare_parameter("rate_hz", 1000.0, ParameterDescriptor(
            description=f"physics rate [Hz], [{RATE_RANGE_HZ[0]:g}, {RATE_RANGE_HZ[1]:g}]",
            floating_point_range=[FloatingPointRange(from_value=RATE_RANGE_HZ[0], to_value=RATE_RANGE_HZ[1])],
            **ro))
        self.declare_parameter("task", "type: hover\nalt_m: 10\n", ParameterDescriptor(
            description="flight task: YAML text or a path to a .yaml file (schema in the hil_dynamics README)",
            **ro))
        self.declare_parameter("seed", 0, ParameterDescriptor(
            description="seed of the gust process (same seed = same run)",
            integer_range=[IntegerRange(from_value=0, to_value=2**62, step=1)], **ro))
        self.declare_parameter("mode", "realtime", ParameterDescriptor(
            description="'realtime' (wall-clock paced) or 'lockstep' (publishes /clock; others use_sim_time)",
            **ro))
        self.declare_parameter("wind", "", ParameterDescriptor(
            description="wind: YAML text or .yaml path (vel_ned_mps | speed_mps + from_deg, gust_std_mps, "
                        "gust_tau_s: a number or [n, e, d]; the campaign's wind block); '' = calm", **ro))
        self.declare_parameter("ambient", "", ParameterDescriptor(
            description="ambient: YAML text or .yaml path (sea_level_temp_degc, pressure_offset_pa, schedule); "
                        "'' = ISA", **ro))
        self.declare_parameter("start_epoch_utc", "", ParameterDescriptor(
            description="UTC time of sim time 0 for the WMM, ISO-8601; '' = 2026-01-01T00:00:00Z", **ro))
        self.declare_parameter("use_external_actuators", "auto", ParameterDescriptor(
            description="'auto' (first external ActuatorCommand takes over), 'true' or 'false'", **ro))
        self.declare_parameter("odom_rate_hz", 50.0, ParameterDescriptor(
            description="/hil/odom and /tf rate in sim time [Hz], [0, 1000]; 0 = off",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0)]))
        self.declare_parameter("tick_hz", 250.0, ParameterDescriptor(
            description="executor timer rate [Hz] (realtime: steps due per tick are run), [10, 2000]",
            floating_point_range=[FloatingPointRange(from_value=10.0, to_value=2000.0)], **ro))
        self.declare_parameter("max_lag_s", 0.1, ParameterDescriptor(
            description="realtime: backlog above which steps are dropped and an overrun counted [s], (0, 10]",
            floating_point_range=[FloatingPointRange(from_value=0.001, to_value=10.0)]))
        self.declare_parameter("max_speed_factor", 1.0, ParameterDescriptor(
            description="lockstep with the built-in controller: cap on sim time per wall time; 0 = unlimited",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10000.0)]))
        self.declare_parameter("lockstep_timeout_s", 1.0, ParameterDescriptor(
            description="lockstep with an external autopilot: wall time to wait for a command [s], (0, 60]",
            floating_point_range=[FloatingPointRange(from_value=0.001, to_value=60.0)]))
        self.declare_parameter("lockstep_period_s", 0.0, ParameterDescriptor(
            description="lockstep with an external autopilot: how far [s] of sim time the dynamics runs past the "
                        "step the newest command answers (PX4: its HIL_SENSOR period 0.004); 0 = one physics step",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1.0)], **ro))
        self.declare_parameter("lockstep_start", "paced", ParameterDescriptor(
            description="lockstep with an external autopilot, before its first command: 'paced' (PX4 / gazebo-"
                        "classic: run paced on the ground, disarmed) or 'wait' (take no step until the first "
                        "command answers t = 0: a deterministic start for a DUT that answers every step)", **ro))
        self.declare_parameter("wait_for_subscribers", 0, ParameterDescriptor(
            description="do not start stepping before /hil/truth has this many subscriptions (0 = start at once)",
            integer_range=[IntegerRange(from_value=0, to_value=1000, step=1)], **ro))
        self.declare_parameter("recorder_progress", "", ParameterDescriptor(
            description="lockstep: the recorder's ~/progress topic to wait for ('' = no flow control)", **ro))
        self.declare_parameter("recorder_lead_s", 0.05, ParameterDescriptor(
            description="lockstep flow control: sim time [s] the dynamics may run past the recorder's progress",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10.0)], **ro))
        self.declare_parameter("recorder_timeout_s", 5.0, ParameterDescriptor(
            description="lockstep flow control: wall time [s] without progress before stepping one lead anyway",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=600.0)], **ro))
        self.declare_parameter("duration_s", 0.0, ParameterDescriptor(
            description="stop stepping after this sim time [s]; 0 = run until shut down",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e7)], **ro))

        def p(name: str) -> Any:
            return self.get_parameter(name).value

        mode = str(p("mode"))
        if mode not in MODES:
            raise DynamicsError(f"parameter 'mode': {mode!r} not allowed; allowed {list(MODES)}")
        ext = str(p("use_external_actuators")).lower()
        if ext not in EXTERNAL:
            raise DynamicsError(f"parameter 'use_external_actuators': {ext!r} not allowed; allowed {list(EXTERNAL)}")
        task = _read_yaml_param(str(p("task")), "task")
        if task is None:
            raise DynamicsError("parameter 'task': required (YAML text or a .yaml path)")
        self.sim = Simulator(
            str(p("vehicle")), task, rate_hz=float(p("rate_hz")), seed=int(p("seed")),
            home_lla=(float(p("home_lat_deg")), float(p("home_lon_deg")), float(p("home_alt_m"))),
            wind=_read_yaml_param(str(p("wind")), "wind"), ambient=_read_yaml_param(str(p("ambient")), "ambient"),
            start_epoch_utc=str(p("start_epoch_utc")) or None,
        )
        self.mode = mode
        self.external_policy = ext
        self.external = ext == "true"
        self.n_act = self.sim.airframe.n_act
        # an external autopilot starts disarmed with zero controls (PX4 on the ground, before it arms)
        self._u_ext = self.sim.controls if ext == "auto" else np.zeros(self.n_act)
        self._armed_ext = ext == "auto"
        self._t_answered_ns: int | None = None  # step time the newest external command answers
        self._dt_ns = int(round(1e9 / self.sim.rate_hz))
        self.lockstep_lead_ns = max(int(round(float(p("lockstep_period_s")) * 1e9)), self._dt_ns)
        self.stale_commands = 0
        start = str(p("lockstep_start"))
        if start not in ("paced", "wait"):
            raise DynamicsError(f"parameter 'lockstep_start': {start!r} not allowed; allowed: paced, wait")
        self.paced_start = start == "paced"
        self.odom_rate_hz = float(p("odom_rate_hz"))
        self.max_lag_s = float(p("max_lag_s"))
        self.max_speed_factor = float(p("max_speed_factor"))
        self.lockstep_timeout_s = float(p("lockstep_timeout_s"))
        self.duration_ns = int(round(float(p("duration_s")) * 1e9))
        self.wait_for_subscribers = int(p("wait_for_subscribers"))
        self._started = self.wait_for_subscribers == 0
        progress_topic = str(p("recorder_progress")) if mode == "lockstep" else ""
        self._recorder_lead_ns = max(int(round(float(p("recorder_lead_s")) * 1e9)), self._dt_ns)
        self.recorder_timeout_s = float(p("recorder_timeout_s"))
        self._recorder_ns: int | None = None  # the recorder's progress (None: not heard yet)
        self._recorder_heard = time.monotonic()
        self.recorder_timeouts = 0
        self.recorder_waits = 0  # ticks on which the recorder held the dynamics
        self.states_published = 0  # /hil/truth messages (said at exit, to compare with a bag)
        self.overruns = 0
        self.timeouts = 0
        self.rejected_commands = 0
        self.steps = 0
        self._next_odom_ns = 0
        self.add_on_set_parameters_callback(self._on_set)

        self._msg = VehicleState()
        self.pub_truth = self.create_publisher(VehicleState, "/hil/truth", QOS_RELIABLE)
        self.pub_odom = self.create_publisher(Odometry, "/hil/odom", QOS_COMMAND)
        self.pub_tf = self.create_publisher(TFMessage, "/tf", QOS_COMMAND) if TFMessage is not None else None
        if self.pub_tf is None:
            self.get_logger().warning("tf2_msgs is not installed: /tf is not published (/hil/odom carries the pose)")
        self.pub_clock = self.create_publisher(Clock, "/clock", QOS_COMMAND) if mode == "lockstep" else None
        self.sub_progress = None
        if progress_topic:
            self.sub_progress = self.create_subscription(Int64, progress_topic, self._on_progress, QOS_LATCHED)
        self.sub_cmd = None
        if ext != "false":
            self.sub_cmd = self.create_subscription(ActuatorCommand, "/hil/actuators", self._on_command, QOS_COMMAND)

        self._wall0 = time.monotonic()
        self._k0 = self.sim.step_index
        self._waiting_since = time.monotonic()
        self._published_k = -1  # step index of the last published state
        if self.external and self._started:
            self._publish_current()  # t = 0: what the autopilot sees first
        period = 1.0 / float(p("tick_hz"))
        self.timer = self.create_timer(period, self._tick)
        self.get_logger().info(
            f"dynamics: {self.sim.airframe.name} ({self.sim.airframe.kind}) at {self.sim.rate_hz:g} Hz, "
            f"{mode}, actuators {ext}, task {task.get('type') if isinstance(task, dict) else task!r}")

    # ------------------------------------------------------------------ parameters
    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        for prm in params:
            if prm.name == "odom_rate_hz":
                v = float(prm.value)
                if not 0.0 <= v <= 1000.0:
                    return SetParametersResult(successful=False, reason="odom_rate_hz: must be within [0, 1000] Hz")
            elif prm.name == "max_lag_s":
                if not 0.001 <= float(prm.value) <= 10.0:
                    return SetParametersResult(successful=False, reason="max_lag_s: must be within [0.001, 10] s")
            elif prm.name == "max_speed_factor":
                if not 0.0 <= float(prm.value) <= 10000.0:
                    return SetParametersResult(successful=False, reason="max_speed_factor: within [0, 10000]")
            elif prm.name == "lockstep_timeout_s":
                if not 0.001 <= float(prm.value) <= 60.0:
                    return SetParametersResult(successful=False, reason="lockstep_timeout_s: within [0.001, 60] s")
        for prm in params:
            if prm.name in ("odom_rate_hz", "max_lag_s", "max_speed_factor", "lockstep_timeout_s"):
                setattr(self, prm.name, float(prm.value))
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ commands
    def _on_command(self, msg: ActuatorCommand) -> None:
        try:
            u, armed, t_cmd_ns, source = actuators_from_msg(msg, self.n_act)
        except DynamicsError as exc:
            self.rejected_commands += 1
            self.get_logger().warning(f"/hil/actuators rejected: {exc}", throttle_duration_sec=2.0)
            return
        if not self.external:
            if self.external_policy != "auto" or source == ActuatorCommand.SOURCE_INTERNAL:
                return
            self.external = True
            self.get_logger().info(f"external actuator commands (source {source}) take over")
            self._publish_current()
        self._u_ext = u
        self._armed_ext = armed
        # the step this command answers (its own stamp in lockstep; the newest state otherwise)
        answered = min(t_cmd_ns, self.sim.t_ns) if msg.lockstep else self.sim.t_ns
        if self._t_answered_ns is not None and answered <= self._t_answered_ns:
            self.stale_commands += 1
        else:
            self._t_answered_ns = answered
            self._waiting_since = time.monotonic()  # the autopilot made progress
        if self.mode == "lockstep" and self._started:
            self._advance()

    # ------------------------------------------------------------------ stepping
    def _on_progress(self, msg: Int64) -> None:
        now = time.monotonic()
        if self._recorder_ns is None:  # the recorder is ready: the paced clock starts now, not at launch
            self._wall0, self._k0 = now, self.sim.step_index
            self.get_logger().info(f"flow control: the recorder is ready ({self.sub_progress.topic_name})")
        self._recorder_ns = int(msg.data) if self._recorder_ns is None else max(self._recorder_ns, int(msg.data))
        self._recorder_heard = now

    def _recorder_allows(self, n: int) -> int:
        """How many of ``n`` steps the recorder's progress allows (flow control; all without it)."""
        if self.sub_progress is None:
            return n
        now = time.monotonic()
        if self._recorder_ns is None:  # not ready yet: no step before it is (nothing recorded is lost)
            self.recorder_waits += 1
            if now - self._recorder_heard > self.recorder_timeout_s:
                self._recorder_heard = now
                self.get_logger().warning(f"flow control: waiting for the recorder to be ready on "
                                          f"{self.sub_progress.topic_name}", throttle_duration_sec=5.0)
            return 0
        limit = self._recorder_ns + self._recorder_lead_ns
        allowed = max(0, (limit - self.sim.t_ns) // self._dt_ns)
        if allowed == 0 and now - self._recorder_heard > self.recorder_timeout_s:
            self.recorder_timeouts += 1
            self._recorder_heard = now
            self.get_logger().warning(
                f"flow control: no recorder progress for {self.recorder_timeout_s:g} s at t={self.sim.t_ns / 1e9:.3f} s;"
                f" stepping one lead ({self.recorder_timeouts} timeouts)", throttle_duration_sec=2.0)
            self._recorder_ns = max(self._recorder_ns, self.sim.t_ns - self._recorder_lead_ns)
            return min(n, max(1, self._recorder_lead_ns // self._dt_ns))
        if allowed < n:
            self.recorder_waits += 1
        return min(n, int(allowed))

    def _done(self) -> bool:
        return self.duration_ns > 0 and self.sim.t_ns >= self.duration_ns

    def _may_step(self) -> bool:
        """Lockstep with an autopilot: the next step stays within the lead past the answered step."""
        if self._t_answered_ns is None:
            return False
        return (self.sim.t_ns + self._dt_ns <= self._t_answered_ns + self.lockstep_lead_ns
                and self._recorder_allows(1) == 1)

    def _advance(self) -> None:
        """Take the steps the newest answer releases (one lead window at most)."""
        while self._may_step() and not self._done():
            self._step_external()

    def _step_external(self) -> None:
        """Lockstep with an autopilot: one step with the newest command."""
        if self._done():
            return
        row = self.sim.step(self._u_ext, armed=self._armed_ext)
        self.steps += 1
        self._publish(row)
        self._waiting_since = time.monotonic()

    def _tick(self) -> None:
        if self._done():
            return
        now = time.monotonic()
        if not self._started:
            if self.pub_truth.get_subscription_count() < self.wait_for_subscribers:
                return
            self._started = True
            self._wall0 = now
            self._k0 = self.sim.step_index
            self._waiting_since = now
            if self.external:
                self._publish_current()  # t = 0: what the autopilot sees first
        if self.mode == "lockstep" and self.external and self._t_answered_ns is None and self.paced_start:
            self._paced(now)  # before the autopilot's first answer: paced, zero controls, disarmed
            return
        if self.mode == "lockstep" and self.external:
            if now - self._waiting_since > self.lockstep_timeout_s:
                self.timeouts += 1
                self.get_logger().warning(
                    f"lockstep: no actuator command for {self.lockstep_timeout_s:g} s at t={self.sim.t_ns / 1e9:.3f} s;"
                    f" stepping with the last one ({self.timeouts} timeouts)", throttle_duration_sec=2.0)
                self._step_external()
            return
        rate = self.sim.rate_hz
        if self.mode == "realtime":
            due = int((now - self._wall0) * rate) + self._k0 - self.sim.step_index
            max_due = int(self.max_lag_s * rate)
            if due > max_due:
                self.overruns += 1
                self.get_logger().warning(
                    f"realtime overrun: {due} steps ({due / rate * 1e3:.1f} ms) behind; dropping the backlog "
                    f"({self.overruns} overruns)", throttle_duration_sec=2.0)
                self._wall0 = now
                self._k0 = self.sim.step_index
                due = 1
            self._run(due)
        else:  # lockstep, built-in controller
            self._paced(now)

    def _paced(self, now: float) -> None:
        """Lockstep steps at ``max_speed_factor`` times real time (0: as fast as possible)."""
        rate = self.sim.rate_hz
        if self.max_speed_factor > 0.0:
            due = int((now - self._wall0) * rate * self.max_speed_factor) + self._k0 - self.sim.step_index
            self._run(min(due, int(rate * 0.05 * self.max_speed_factor) + 1))
        else:
            deadline = now + self.timer.timer_period_ns * 1e-9
            while time.monotonic() < deadline and not self._done():
                self._run(50)

    def _run(self, n: int) -> None:
        if self.mode == "lockstep":
            n = self._recorder_allows(n)
        if n <= 0 or not self.context.ok():  # asked to stop (SIGINT): no state nobody will receive
            return
        if self.duration_ns > 0:
            left = int(math.ceil((self.duration_ns - self.sim.t_ns) * self.sim.rate_hz / 1e9))
            n = min(n, max(left, 0))
            if n == 0:
                return
        if self.external:  # realtime with an autopilot: hold its last command over the steps
            for _ in range(n):
                self._publish(self.sim.step(self._u_ext, armed=self._armed_ext))
        else:
            # run() returns the states t_k .. t_k+n-1 (t_k+n is published by the next tick)
            batch = self.sim.run(n)
            for i in range(len(batch)):
                self._publish(batch, i)
        self.steps += n

    def _publish_current(self) -> None:
        if self._published_k != self.sim.step_index:
            self._publish(self.sim.state_row())

    # ------------------------------------------------------------------ output
    def _publish(self, truth: TruthBatch, i: int = 0) -> None:
        t_ns = int(truth.t_ns[i])
        self._published_k = int(round(t_ns * self.sim.rate_hz / 1e9))
        # one message object reused: publish() serialises at once, and building a VehicleState costs more
        # than filling one
        if not self.context.ok():  # stopping: a state published now would be counted but never delivered
            return
        self.pub_truth.publish(truth_to_msg(truth, i, self._msg))
        self.states_published += 1
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=stamp_from_ns(t_ns)))
        if self.odom_rate_hz > 0.0 and t_ns >= self._next_odom_ns:
            self.pub_odom.publish(odometry_from_truth(truth, i))
            if self.pub_tf is not None:
                self.pub_tf.publish(TFMessage(transforms=[transform_from_truth(truth, i)]))
            period = int(round(1e9 / self.odom_rate_hz))
            self._next_odom_ns = (t_ns // period + 1) * period


def _report_counts(node: DynamicsNode) -> None:
    import sys

    print(f"{node.get_name()}: {node.states_published} states published on /hil/truth "
          f"({node.recorder_timeouts} flow-control timeouts)", file=sys.stderr)


def main(args: list[str] | None = None) -> None:
    # stopped between callbacks: its count of /hil/truth is then exactly what it sent (issue 16)
    status = run_node(DynamicsNode, args, errors=(DynamicsError,), on_exit=_report_counts, between_callbacks=True)
    if status:
        raise SystemExit(status)

if __name__ == "__main__":
    main()
