"""autopilot_node: the reference autopilot (device under test) on the ROS graph, in lockstep.

A thin shell over ``hil_autopilot.models.autopilot.ReferenceAutopilot``: sensor messages in
(REP-103, converted by ``hil_autopilot.conversions``), one ``hil_msgs/ActuatorCommand`` per physics
step out. It sees the platform only as a real autopilot does: the sensor topics, /clock and the
actuator topic; never the truth.

Lockstep rule (what makes the graph deterministic). The dynamics node publishes the state of step
t_k and /clock = t_k, then waits for one ActuatorCommand. The node answers step t_k only once,
for every configured sensor instance, the sample of the sensor's grid (``k / rate_hz``) that is the
last one stamped BEFORE t_k is complete. A sample is complete when its ``/hil/<inst>/label``
(hil_msgs/FaultLabel) has arrived: every sensor node publishes a label for every grid sample, after
the sample's data messages (which a fault may have dropped), so the label is the end marker of a
sample whether or not data came with it. Each sample goes to the autopilot as it completes; its
core takes, at a period at ``t``, only the samples stamped before ``t`` (the rule lives there, for
the node and the offline runner alike), so a sample stamped at or after the step being answered
(already there because a sensor node was quicker than this node) waits in the core for the next
period. So the autopilot sees, at every period, exactly the samples stamped before
the period's time, whatever the arrival order: the offline runner (hil_campaigns.closedloop) feeds
the same samples at the same times. The control period runs at the first step at or after each
``k / control.rate_hz`` (every 4th step at 1 kHz physics and 250 Hz control); between periods the
node answers with the command in force. Before the first period (the steps of the first control
period) that command is the ``airborne_start`` block's ``controls`` (the dynamics' trim; default:
the parameter file's hover throttle on every motor) or zeros on the ground, armed.

Backstops (each counted, logged throttled, and a reason for a non-deterministic run): a data
message arriving after its label (``late_samples``, dropped); a step not answered within
``sample_timeout_s`` wall seconds (answered with what has arrived: ``incomplete_steps``); a newer
/clock before an older step was answered (``skipped_steps``: the dynamics timed out and stepped).

The node boots at the first /clock it sees: the airborne start (if any) takes that time, and only
samples stamped from then on are waited for (a node that joins a running graph does not wait for
samples published before it subscribed).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import FluidPressure, Imu, MagneticField, NavSatFix, Temperature

from hil_autopilot.conversions import (
    baro_from_msg,
    command_fields,
    estimate_fields,
    event_fields,
    gnss_from_msgs,
    imu_from_msg,
    mag_from_msg,
    status_fields,
)
from hil_autopilot.errors import AutopilotError
from hil_autopilot.models.autopilot import ReferenceAutopilot
from hil_autopilot.models.mission import MissionItem, compile_mission
from hil_autopilot.models.params import Params, load_params
from hil_autopilot.models.params import resolve_params as resolve_params_file
from hil_common.config import Ctx, Doc, Fields, allowed
from hil_common.qos import QOS_COMMAND, QOS_RELIABLE
from hil_common.rosenv import run_node
from hil_common.stamps import stamp_from_ns, stamp_to_ns
from hil_msgs.msg import ActuatorCommand, AutopilotEvent, EstimatorStatus, FaultLabel, GnssStatus

__all__ = ["AutopilotNode", "command_msg", "estimate_msg", "event_msg", "load_airborne_start", "load_mission", "main",
           "resolve_params", "status_msg"]

KINDS = ("imu", "mag", "baro", "gnss")
DEFAULT_RATES_HZ = {"imu": 1000.0, "mag": 50.0, "baro": 100.0, "gnss": 5.0}  # the default chips' grids
_ITEM_FIELDS = tuple(f.name for f in fields(MissionItem))
_ITEM_DEFAULTS = {f.name: f.default for f in fields(MissionItem) if f.name not in ("kind", "pos_ned_m")}


# ---------------------------------------------------------------------- parameter parsing (pure)
def _yaml_value(value: str, name: str) -> tuple[Any, Ctx] | None:
    """A parameter holding YAML text or the path of a .yaml file ('' = None): the data and the
    ``Ctx`` whose errors name ``file:line`` (or ``parameter 'name':line``) and the field under ``name``."""
    if not value.strip():
        return None
    text, source = value, f"parameter '{name}'"
    if "\n" not in value and Path(value).suffix in (".yaml", ".yml"):
        p = Path(value)
        if not p.is_file():
            raise AutopilotError(f"parameter '{name}': file {value!r} not found")
        try:
            text = p.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise AutopilotError(f"parameter '{name}': {value}: {getattr(exc, 'strerror', None) or exc}") from None
        source = str(p)
    doc = Doc(text, source, AutopilotError)
    data, marks = doc.data, doc.marks
    if isinstance(data, Mapping) and set(data) == {name}:  # {mission: [...]}: the paths already say it
        data = data[name]
    else:
        marks = {(name,) + k: v for k, v in marks.items()}
    return data, Ctx(marks, source, AutopilotError)


def resolve_params(name: str) -> Path:
    """The autopilot parameter file of the ``params`` parameter: a .yaml path, or a name in
    config/autopilot (``hil_autopilot.models.params.resolve_params``, the one lookup)."""
    try:
        return resolve_params_file(name)
    except AutopilotError as exc:
        raise AutopilotError(f"parameter 'params': {exc}") from None


def _vec_nan(f: Fields, key: str, n: int) -> tuple[float, ...]:
    """A list of ``n`` finite numbers at ``key``, null = NaN (keep the current value)."""
    v = f.d[key]
    if not isinstance(v, list) or len(v) != n:
        raise f.fail(key, f"must be a list of {n} numbers (null = NaN), got {v!r}")
    items = Fields(f.ctx, {}, f.path + (key,))
    return tuple(math.nan if x is None else items.number(i, x) for i, x in enumerate(v))


def load_mission(value: str) -> list[MissionItem]:
    """Mission items from YAML text or a .yaml file: a list of ``{kind, pos_ned_m, speed_mps, ...}``
    (the MissionItem fields; NED metres about home) or ``{mission: [...]}``; '' = no mission."""
    got = _yaml_value(value, "mission")
    if got is None or got[0] is None:
        return []
    doc, ctx = got
    if not isinstance(doc, list):
        raise ctx.fail(("mission",), "must be a list of mission items (or {mission: [...]})")
    items = []
    for i, it in enumerate(doc):
        f = Fields.at(ctx, it, ("mission", i), _ITEM_FIELDS)
        kw: dict[str, Any] = {"kind": f.str("kind", None)}
        if f.has("pos_ned_m"):
            kw["pos_ned_m"] = _vec_nan(f, "pos_ned_m", 3)
        for k, default in _ITEM_DEFAULTS.items():
            kw[k] = f.num(k, default)  # yaw_rad: absent or null = NaN (keep the heading)
        items.append(MissionItem(**kw))
    try:
        compile_mission(items)
    except AutopilotError as exc:
        raise AutopilotError(f"{ctx.source}: {exc}") from None
    return items


@dataclass(frozen=True)
class AirborneStart:
    pos_ned_m: tuple[float, ...]
    vel_ned_mps: tuple[float, ...] = (0.0, 0.0, 0.0)
    quat_wxyz: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)
    controls: tuple[float, ...] | None = None  # the command in force before the first period


def load_airborne_start(value: str, n_act: int) -> AirborneStart | None:
    """``{pos_ned_m, vel_ned_mps, quat_wxyz, controls}`` from YAML text or a file; '' = ground start."""
    got = _yaml_value(value, "airborne_start")
    if got is None or got[0] is None:
        return None
    doc, ctx = got
    keys = ("pos_ned_m", "vel_ned_mps", "quat_wxyz", "controls")
    if not isinstance(doc, Mapping) or "pos_ned_m" not in doc:
        raise ctx.fail(("airborne_start",), f"must be a mapping with pos_ned_m and optional "
                       f"{allowed(keys[1:])}, or '' (ground start)")
    f = Fields(ctx, doc, ("airborne_start",)).only(keys)
    kw: dict[str, Any] = {}
    for k, n in (("pos_ned_m", 3), ("vel_ned_mps", 3), ("quat_wxyz", 4)):
        if f.has(k):
            kw[k] = f.vec(k, n, None)
    if f.has("controls"):
        kw["controls"] = f.vec("controls", n_act, None, lo=-1.0, hi=1.0)
    return AirborneStart(**kw)


# ---------------------------------------------------------------------- per-sensor input
@dataclass
class _Input:
    """One sensor instance: its parts per stamp (until its label completes the sample), its progress."""

    name: str
    kind: str
    index: int
    period_ns: int
    last_ns: int = -1  # stamp of the last complete sample (label received)
    parts: dict[int, dict[str, Any]] = field(default_factory=dict)
    subs: list[tuple[str, Any]] = field(default_factory=list)  # (part, data subscription)
    grid_warned: bool = False

    def complete_before(self, t_ns: int, t_boot_ns: int) -> bool:
        """Whether the last grid sample stamped before ``t_ns`` (and not before boot) is complete."""
        if t_ns <= 0:
            return True
        last_grid = ((t_ns - 1) // self.period_ns) * self.period_ns
        return last_grid < t_boot_ns or self.last_ns >= last_grid


class AutopilotNode(Node):
    """Sensor topics and /clock in, ActuatorCommand per physics step, estimate / status / events out."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("autopilot", **kwargs)
        ro = {"read_only": True}
        strs = ParameterType.PARAMETER_STRING_ARRAY
        self.declare_parameter("params", "quad_x_f450", ParameterDescriptor(
            description="autopilot parameter file: a name in config/autopilot (quad_x_f450, hexa_x) or a .yaml path",
            **ro))
        self.declare_parameter("imus", ["imu0"], ParameterDescriptor(
            description="IMU instances (1..3), one EKF instance each: subscribes /hil/<imu>/imu", type=strs, **ro))
        self.declare_parameter("mags", ["mag0"], ParameterDescriptor(
            description="magnetometer instances (0..2): /hil/<mag>/mag", type=strs, **ro))
        self.declare_parameter("baros", ["baro0"], ParameterDescriptor(
            description="barometer instances (0..2): /hil/<baro>/pressure + temperature", type=strs, **ro))
        self.declare_parameter("gnss", ["gnss0"], ParameterDescriptor(
            description="GNSS instances (0..2): /hil/<gnss>/fix + vel + status", type=strs, **ro))
        for kind in KINDS:
            self.declare_parameter(f"{kind}_rate_hz", DEFAULT_RATES_HZ[kind], ParameterDescriptor(
                description=f"sample grid of the {kind} instances [Hz] (the chip file's rate the sensor node "
                            "uses): the lockstep rule waits for the last grid sample before each step",
                floating_point_range=[FloatingPointRange(from_value=0.1, to_value=10000.0)], **ro))
        self.declare_parameter("mission", "- {kind: hold, pos_ned_m: [0.0, 0.0, -10.0], duration_s: -1.0}\n",
                               ParameterDescriptor(
            description="mission: YAML text or .yaml path, a list of MissionItem mappings (kind hold|goto|orbit|"
                        "takeoff|land, pos_ned_m [m, NED about home, null = current], speed_mps, acceptance_m, "
                        "duration_s, yaw_rad, radius_m, direction, rate_mps); '' = none", **ro))
        self.declare_parameter("airborne_start", "", ParameterDescriptor(
            description="start in the air: YAML {pos_ned_m [m], vel_ned_mps [m/s], quat_wxyz (FRD->NED), "
                        "controls (command before the first period, default hover throttle)}; '' = on the ground",
            **ro))
        self.declare_parameter("status_rate_hz", 50.0, ParameterDescriptor(
            description="/hil/dut/estimate and /hil/dut/status rate in sim time [Hz], [0.1, 1000]",
            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=1000.0)], **ro))
        self.declare_parameter("sample_timeout_s", 2.0, ParameterDescriptor(
            description="wall time to wait for a step's sensor samples before answering with what arrived [s]",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=60.0)], **ro))

        def p(name: str) -> Any:
            return self.get_parameter(name).value

        names = {kind: list(p(f"{kind}s" if kind != "gnss" else "gnss") or []) for kind in KINDS}
        all_names = [n for kind in KINDS for n in names[kind]]
        if len(set(all_names)) != len(all_names):
            raise AutopilotError(f"parameters imus/mags/baros/gnss: instance names must be unique, got {all_names}")
        for kind, (lo, hi) in {"imu": (1, 3), "mag": (0, 2), "baro": (0, 2), "gnss": (0, 2)}.items():
            pname = f"{kind}s" if kind != "gnss" else "gnss"
            if not lo <= len(names[kind]) <= hi:
                raise AutopilotError(f"parameter '{pname}': {len(names[kind])} instances {names[kind]}; allowed "
                                     f"{lo} to {hi}")
        for n in all_names:
            if not n or not n.replace("_", "").isalnum():
                raise AutopilotError(f"parameters imus/mags/baros/gnss: {n!r} is not a name of letters, digits, '_'")
        self.params: Params = load_params(resolve_params(str(p("params"))))
        self.mission = load_mission(str(p("mission")))
        self.ap = ReferenceAutopilot(self.params, self.mission, n_imu=len(names["imu"]), n_mag=len(names["mag"]),
                                     n_baro=len(names["baro"]), n_gnss=len(names["gnss"]))
        self.n_act = self.ap.n_act
        self.start = load_airborne_start(str(p("airborne_start")), self.n_act)
        self.period_ns = int(round(1e9 / float(self.params.control.rate_hz)))
        self.status_every = max(1, int(round(float(self.params.control.rate_hz) / float(p("status_rate_hz")))))
        self.sample_timeout_s = float(p("sample_timeout_s"))
        self.inputs: list[_Input] = []
        for kind in KINDS:
            period = int(round(1e9 / float(p(f"{kind}_rate_hz"))))
            for i, n in enumerate(names[kind]):
                self.inputs.append(_Input(n, kind, i, period))

        # counters (README "autopilot_node")
        self.steps_answered = 0
        self.periods = 0
        self.late_samples = 0
        self.incomplete_steps = 0
        self.skipped_steps = 0
        self.status_published = 0
        self.events_published = 0

        self._t_boot: int | None = None
        self._pending: int | None = None
        self._pending_wall = 0.0
        self._answered = -1
        self._next_period_ns = 0
        self._u = np.zeros(self.n_act)
        self._armed = True

        self.pub_cmd = self.create_publisher(ActuatorCommand, "/hil/actuators", QOS_COMMAND)
        self.pub_est = self.create_publisher(Odometry, "/hil/dut/estimate", QOS_COMMAND)
        self.pub_status = self.create_publisher(EstimatorStatus, "/hil/dut/status", QOS_RELIABLE)
        self.pub_events = self.create_publisher(AutopilotEvent, "/hil/dut/events", QOS_RELIABLE)
        topics: dict[str, tuple[tuple[str, str, Any], ...]] = {
            "imu": (("imu", "imu", Imu),), "mag": (("mag", "mag", MagneticField),),
            "baro": (("pressure", "pressure", FluidPressure), ("temp", "temperature", Temperature)),
            "gnss": (("fix", "fix", NavSatFix), ("vel", "vel", TwistWithCovarianceStamped),
                     ("status", "status", GnssStatus)),
        }
        for s in self.inputs:
            for part, topic, typ in topics[s.kind]:
                sub = self.create_subscription(typ, f"/hil/{s.name}/{topic}", partial(self._part, s, part),
                                               QOS_RELIABLE)
                s.subs.append((part, sub))
            self.create_subscription(FaultLabel, f"/hil/{s.name}/label", partial(self._on_label, s), QOS_RELIABLE)
        self.create_subscription(ClockMsg, "/clock", self._on_clock, QOS_COMMAND)
        self.create_timer(min(0.05, self.sample_timeout_s / 2), self._watchdog,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"autopilot: {self.params.vehicle}, {len(self.mission)} mission items, "
            f"{'airborne' if self.start else 'ground'} start, control {1e9 / self.period_ns:g} Hz, sensors "
            f"{[s.name for s in self.inputs]}")

    # ------------------------------------------------------------------ sensor input
    def _part(self, s: _Input, part: str, msg: Any) -> None:
        t = stamp_to_ns(msg.header.stamp)
        if t <= s.last_ns:  # its label is already in: the sample was closed without it
            self.late_samples += 1
            self.get_logger().warning(f"{s.name} {part} stamped {t} ns arrived after its label: dropped "
                                      f"({self.late_samples} late)", throttle_duration_sec=2.0)
            return
        s.parts.setdefault(t, {})[part] = msg

    def _on_label(self, s: _Input, msg: FaultLabel) -> None:
        t = stamp_to_ns(msg.header.stamp)
        if t <= s.last_ns:
            return
        if t % s.period_ns and not s.grid_warned:
            s.grid_warned = True
            self.get_logger().warning(f"{s.name}: sample at {t} ns is off the {1e9 / s.period_ns:g} Hz grid: set "
                                      f"{s.kind}_rate_hz to the sensor's rate (the lockstep rule needs it)")
        self._drain(s)
        for stale in [k for k in s.parts if k < t]:  # data whose label never came
            del s.parts[stale]
        parts = s.parts.pop(t, {})
        sample = self._sample(s, t, parts)
        if sample is not None:
            self._push(s, t, sample)
        s.last_ns = t
        self._try_answer()

    def _drain(self, s: _Input) -> None:
        """Take the data messages of ``s`` already received. The executor takes one message per ready
        subscription per wait, so a label can be handled before the data published ahead of it (one
        sensor node, one participant: the data reaches this participant first); taking them here
        keeps "data before its label" true in this node."""
        for part, sub in s.subs:
            for _ in range(10_000):
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
                if got is None:
                    break
                self._part(s, part, got[0])

    def _push(self, s: _Input, t_ns: int, v: Any) -> None:
        """A complete sample to the autopilot as it completes: the core takes it at the first period
        after its stamp (``t < t_ns``), whatever the order of arrival against /clock."""
        ap = self.ap
        if s.kind == "imu":
            ap.push_imu(s.index, t_ns, v[0], v[1])
        elif s.kind == "mag":
            ap.push_mag(s.index, t_ns, v)
        elif s.kind == "baro":
            ap.push_baro(s.index, t_ns, v[0], v[1])
        else:
            ap.push_gnss(s.index, **v)

    @staticmethod
    def _sample(s: _Input, t: int, parts: dict[str, Any]) -> Any:
        """What ``push_<kind>`` takes for one complete sample, or None when no data came with it."""
        if s.kind == "imu":
            m = parts.get("imu")
            return imu_from_msg(m)[1:] if m is not None else None
        if s.kind == "mag":
            m = parts.get("mag")
            return mag_from_msg(m)[1] if m is not None else None
        if s.kind == "baro":
            m = parts.get("pressure")
            if m is None:
                return None
            temp = parts.get("temp")
            return baro_from_msg(m, float(temp.temperature) if temp is not None else math.nan)[1:]
        status = parts.get("status")
        if status is None:
            return None
        return gnss_from_msgs(parts.get("fix"), parts.get("vel"), status)

    # ------------------------------------------------------------------ lockstep
    def _on_clock(self, msg: ClockMsg) -> None:
        t = stamp_to_ns(msg.clock)
        if t <= self._answered or t == self._pending:
            return
        if self._pending is not None:
            self.skipped_steps += 1
            self.get_logger().warning(f"step {self._pending} ns not answered before the next /clock ({t} ns): the "
                                      f"dynamics stepped without it ({self.skipped_steps} skipped)",
                                      throttle_duration_sec=2.0)
        if self._t_boot is None:
            self._boot(t)
        self._pending = t
        self._pending_wall = time.monotonic()
        self._try_answer()

    def _boot(self, t: int) -> None:
        self._t_boot = t
        self._next_period_ns = t + self.period_ns
        if self.start is not None:
            st = self.start
            self.ap.airborne_start(t, st.pos_ned_m, st.vel_ned_mps, st.quat_wxyz)
            hover = float(self.params.airframe.hover_throttle)
            self._u = np.array(st.controls if st.controls is not None else [hover] * self.n_act, dtype=float)
        self._publish_events()

    def _try_answer(self) -> None:
        t = self._pending
        if t is None:
            return
        boot = self._t_boot if self._t_boot is not None else t
        for s in self.inputs:
            if not s.complete_before(t, boot):
                return
        self._answer(t)

    def _watchdog(self) -> None:
        if self._pending is None or time.monotonic() - self._pending_wall < self.sample_timeout_s:
            return
        self.incomplete_steps += 1
        missing = [s.name for s in self.inputs if not s.complete_before(self._pending, self._t_boot or 0)]
        self.get_logger().warning(f"step {self._pending} ns: no complete samples of {missing} within "
                                  f"{self.sample_timeout_s:g} s; answering with what arrived "
                                  f"({self.incomplete_steps} incomplete)", throttle_duration_sec=2.0)
        self._answer(self._pending)

    def _answer(self, t: int) -> None:
        self._pending = None
        self._answered = t
        if t >= self._next_period_ns:
            while self._next_period_ns <= t:
                self._next_period_ns += self.period_ns
            self._u = self.ap.update(t)
            self._armed = self.ap.armed
            if self.periods % self.status_every == 0:
                self._publish_status(t)
            self.periods += 1
            self._publish_events()
        self.pub_cmd.publish(command_msg(t, self._u, self._armed))
        self.steps_answered += 1

    # ------------------------------------------------------------------ telemetry
    def _publish_status(self, t: int) -> None:
        self.pub_est.publish(estimate_msg(self.ap.estimate(), t))
        for i in range(self.ap.n_imu):
            self.pub_status.publish(status_msg(self.ap.status(i), t))
            self.status_published += 1

    def _publish_events(self) -> None:
        for ev in self.ap.drain_events():
            self.pub_events.publish(event_msg(ev))
            self.events_published += 1


# ---------------------------------------------------------------------- output messages (the offline bag's too)
def command_msg(t_ns: int, controls: Any, armed: bool) -> ActuatorCommand:
    """The ActuatorCommand answering step ``t_ns`` (fields: ``hil_autopilot.conversions.command_fields``)."""
    c = ActuatorCommand(**command_fields(t_ns, controls, armed))
    c.header.stamp = stamp_from_ns(t_ns)
    return c


def estimate_msg(e: Any, t_ns: int) -> Odometry:
    """/hil/dut/estimate of an ``Estimate`` at ``t_ns`` (fields: ``conversions.estimate_fields``)."""
    f = estimate_fields(e)
    m = Odometry()
    m.header.stamp = stamp_from_ns(t_ns)
    m.header.frame_id = f["frame_id"]
    m.child_frame_id = f["child_frame_id"]
    pp, o, lin = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist.linear
    pp.x, pp.y, pp.z = f["position"]
    o.x, o.y, o.z, o.w = f["orientation"]
    lin.x, lin.y, lin.z = f["linear"]
    m.pose.covariance = f["pose_covariance"]
    m.twist.covariance = f["twist_covariance"]
    return m


def status_msg(st: Any, t_ns: int) -> EstimatorStatus:
    """/hil/dut/status of one instance's ``EstimatorStatus`` (fields: ``conversions.status_fields``)."""
    m = EstimatorStatus(**status_fields(st))
    m.header.stamp = stamp_from_ns(t_ns)
    return m


def event_msg(ev: Any) -> AutopilotEvent:
    """/hil/dut/events of one ``Event`` (fields: ``conversions.event_fields``)."""
    m = AutopilotEvent(**event_fields(ev))
    m.header.stamp = stamp_from_ns(ev.t_ns)
    return m


def _report(node: Any) -> None:
    import sys

    print(f"{node.get_name()}: {node.steps_answered} steps answered, {node.periods} control periods, "
          f"{node.late_samples} late samples, {node.incomplete_steps} incomplete, {node.skipped_steps} skipped",
          file=sys.stderr)


def main(args: list[str] | None = None) -> None:
    status = run_node(AutopilotNode, args, errors=(AutopilotError,), on_exit=_report)
    if status:
        raise SystemExit(status)


if __name__ == "__main__":
    main()
