"""fault_injector: holds the scheduled faults, serves inject/clear/list/load_campaign, publishes them.

The node is the one authority on which faults exist. It never applies a fault itself: it publishes
the whole set latched on ``/hil/faults/set`` (reliable, transient local, depth 1, ``revision`` +1 on
every change) and the sensor nodes and the bridge apply the faults aimed at them at the samples
whose stamps fall in the window, so onset is sample-exact however late the set arrives.

Every request is validated completely before anything changes (``FaultSchedule`` of
:mod:`hil_faults.models.schedule`): a refused
request (unknown target or mode, NaN/inf, negative duration, magnitude out of range, onset in the
past when ``forbid_past_onset``, unknown or duplicate id, bad campaign file) returns
``accepted=False`` with a reason naming the field and the allowed values, publishes a ``rejected``
FaultEvent, and leaves the schedule untouched. A timer on the node clock (sim time with
``use_sim_time``) publishes ``active``/``inactive`` events when a window opens or closes; their
``t_ns`` is the exact transition time (onset, end, or the intermittency switch found by bisection:
``schedule.tick_events``, the search the offline runner uses too).
Services sit in their own callback group so they never wait behind the timer.

The timer looks only at the faults whose next transition is due (``schedule.TickQueue``, a heap by
``next_transition_ns``), and sleeps until the next one: after each tick it is re-armed for the
earliest due transition, at least ``tick_period_s`` and at most ``IDLE_PERIOD_S`` ahead (the cap
bounds how late a clock that went back, a new run, is noticed); a new fault re-arms it for one
tick period. An idle injector with 5,000 faults wakes ``1 / IDLE_PERIOD_S`` times a second. LoadCampaign
(``path``, and ``base:`` inside a path or ``yaml_text``) reads only ``.yaml``/``.yml`` files inside the
``campaign_roots`` directories; a path outside them is refused with one message whether or not it
exists, and no refusal echoes a file's text. Every reason is at most ``MAX_REASON_CHARS``.
A fault whose evaluation raises in the timer is logged, counted (``dropped``) and no longer ticked:
the node never exits on a request it accepted.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hil_common.config import MAX_TEXT_BYTES, YAML_SUFFIXES, resolve_config_file
from hil_common.qos import QOS_EVENTS, QOS_LATCHED
from hil_common.rosenv import run_node
from hil_faults.conversions import event_msg, fault_from_msg, fault_set_msg, fault_to_msg
from hil_faults.errors import FaultError
from hil_faults.models import catalog
from hil_faults.models.fault import (
    MAX_ID_BYTES,
    MAX_NAME_BYTES,
    MAX_PARAMS,
    STR_FIELDS,
    FaultCase,
    cut,
    shown,
)
from hil_faults.models.faultlist import campaigns_dir, load_fault_file, parse_fault_source
from hil_faults.models.schedule import (
    FaultSchedule,
    TickQueue,
    next_transition_ns,
    parse_targets,
    tick_events,
)
from hil_msgs.msg import FaultCase as FaultCaseMsg
from hil_msgs.msg import FaultEvent, FaultSet
from hil_msgs.srv import ClearFault, InjectFault, ListFaults, LoadCampaign

__all__ = ["MAX_REASON_CHARS", "FaultInjector", "FaultSchedule", "bounded_copy", "cap_reason", "main",
           "parse_targets", "resolve_campaign_path"]

TIME_BASES = ("sim", "start")
MAX_REASON_CHARS = 200  # longest refusal reason / event detail / log line of a refusal
IDLE_PERIOD_S = 0.25  # longest sleep of the event timer between ticks [s, node clock]
IDLE_PERIOD_NS = int(IDLE_PERIOD_S * 1e9)


def cap_reason(text: str, limit: int = MAX_REASON_CHARS) -> str:
    """``text`` cut to ``limit`` characters, ending in ``...`` when cut."""
    return cut(text, limit)


def bounded_copy(m: FaultCaseMsg) -> FaultCaseMsg:
    """A refused request's fault as the ``rejected`` event carries it: every string cut to
    MAX_ID_BYTES characters (the longest a valid fault holds), param keys to MAX_NAME_BYTES, at most
    MAX_PARAMS params (a 1 MB field never travels on /hil/faults/events). Cuts are plain prefixes."""
    out = FaultCaseMsg()
    for name in FaultCaseMsg.get_fields_and_field_types():
        value = getattr(m, name)
        if name in STR_FIELDS:
            value = value[:MAX_ID_BYTES]
        elif name == "param_keys":
            value = [k[:MAX_NAME_BYTES] for k in list(value)[:MAX_PARAMS]]
        elif name == "param_values":
            value = list(value)[:MAX_PARAMS]
        setattr(out, name, value)
    return out


def resolve_campaign_path(path: str, roots: list[Path]) -> Path:
    """The campaign file ``path`` names (absolute, or relative to / a library name in the first root),
    checked to lie inside ``roots`` and to be a YAML file of at most MAX_TEXT_BYTES; FaultError
    otherwise, with the same message for a path outside the roots whether or not it exists."""
    return resolve_config_file(
        path, fail=lambda msg: FaultError(f"field 'path': {msg}", field="path"), roots=roots,
        default_dir=roots[0] if roots else None, add_suffix=".yaml", suffixes=YAML_SUFFIXES,
        max_bytes=MAX_TEXT_BYTES, what="campaign file", shown=lambda s: shown(s, 80),
        messages={"outside": "{path} is not a campaign file inside the campaign directories ({roots}); "
                             "allowed: .yaml files under them"})


class FaultInjector(Node):
    """The fault_injector node (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("fault_injector", **kwargs)
        self.declare_parameter("targets", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING_ARRAY,
            description="known sensor instances, 'imu0' or 'name:kind' (kind imu|mag|baro|gnss); "
                        "unset/empty = any <kind><n> name; a loaded campaign adds its sensors"))
        self.declare_parameter("campaign", "", ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING, read_only=True,
            description="campaign file (path or name in config/campaigns) whose faults are scheduled at start"))
        self.declare_parameter("forbid_past_onset", True, ParameterDescriptor(
            type=ParameterType.PARAMETER_BOOL,
            description="refuse faults whose onset_s is before the current sim time"))
        self.declare_parameter("time_base", "sim", ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING, read_only=True,
            description="'sim': campaign time = the node clock (use_sim_time, /clock from the dynamics); "
                        "'start': campaign time 0 = when this node started (wall-clock runs)"))
        self.declare_parameter("tick_period_s", 0.01, ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE, read_only=True,
            description="period of the event timer [s] (wall clock), (0, 1]",
            floating_point_range=[FloatingPointRange(from_value=0.001, to_value=1.0)]))
        self.declare_parameter("campaign_roots", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True,
            description="directories LoadCampaign (path and base:) may read campaign files from; "
                        "unset/empty = the workspace's config/campaigns"))
        self.declare_parameter("frame_id", "", ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING, description="header.frame_id of FaultSet and FaultEvent"))
        try:
            targets_value = self.get_parameter("targets").value or []
        except ParameterUninitializedException:  # declared without a value: any <kind><n> name
            targets_value = []
        self._time_base = self.get_parameter("time_base").value
        if self._time_base not in TIME_BASES:
            raise FaultError(f"parameter 'time_base': unknown {self._time_base!r}; allowed: "
                             f"{catalog.allowed(TIME_BASES)}", field="time_base")
        try:
            roots_value = self.get_parameter("campaign_roots").value or []
        except ParameterUninitializedException:
            roots_value = []
        try:
            self.campaign_roots = [Path(r).resolve() for r in roots_value] or [campaigns_dir().resolve()]
        except FaultError:  # no workspace: LoadCampaign refuses every path (yaml_text without base: works)
            self.campaign_roots = []
        self.dropped = 0  # faults the timer could not evaluate (logged, no longer ticked)
        self._queue = TickQueue()
        self._msgs: dict[str, tuple[FaultCase, FaultCaseMsg]] = {}
        self.schedule = FaultSchedule(parse_targets(targets_value),
                                      bool(self.get_parameter("forbid_past_onset").value))
        self.add_on_set_parameters_callback(self._on_set)
        self._origin_ns = self.get_clock().now().nanoseconds if self._time_base == "start" else 0

        self._srv_group = MutuallyExclusiveCallbackGroup()
        self._tick_group = MutuallyExclusiveCallbackGroup()
        self._set_pub = self.create_publisher(FaultSet, "/hil/faults/set", QOS_LATCHED)
        self._event_pub = self.create_publisher(FaultEvent, "/hil/faults/events", QOS_EVENTS)
        self.create_service(InjectFault, "/hil/faults/inject", self._on_inject, callback_group=self._srv_group)
        self.create_service(ClearFault, "/hil/faults/clear", self._on_clear, callback_group=self._srv_group)
        self.create_service(ListFaults, "/hil/faults/list", self._on_list, callback_group=self._srv_group)
        self.create_service(LoadCampaign, "/hil/faults/load_campaign", self._on_load,
                            callback_group=self._srv_group)
        self._states: dict[str, str] = {}
        self._last_tick_ns = self.now_ns()
        campaign = self.get_parameter("campaign").value
        if campaign:
            faults, targets, name = load_fault_file(campaign)
            added, _, _ = self.schedule.load(faults, self.now_s(), replace=True, targets=targets)
            for f in added:
                self._armed(f)
                self._event("armed", f, f"from campaign {name}")
            self.get_logger().info(f"campaign {name}: {len(added)} faults scheduled")
        self._publish_set()
        self._tick_ns = int(round(float(self.get_parameter("tick_period_s").value) * 1e9))
        self._timer = self.create_timer(self._tick_ns * 1e-9, self._tick, callback_group=self._tick_group)

    # -- time --------------------------------------------------------------------------------
    def now_ns(self) -> int:
        """Campaign time [ns]: the node clock (sim time) minus the origin."""
        return self.get_clock().now().nanoseconds - self._origin_ns

    def now_s(self) -> float:
        return self.now_ns() * 1e-9

    # -- parameters --------------------------------------------------------------------------
    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            try:
                if p.name == "targets":
                    targets = parse_targets(p.value or [])
                    self.schedule.targets = targets or None
                elif p.name == "forbid_past_onset":
                    self.schedule.forbid_past_onset = bool(p.value)
                elif p.name == "tick_period_s" and not 0.001 <= float(p.value) <= 1.0:
                    return SetParametersResult(successful=False, reason="tick_period_s: allowed [0.001, 1] s")
            except FaultError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    # -- publishing --------------------------------------------------------------------------
    def _fault_msgs(self) -> list[FaultCaseMsg]:
        """The scheduled faults as messages, each converted once (not on every change or listing)."""
        msgs: list[FaultCaseMsg] = []
        for f in self.schedule.faults:
            cached = self._msgs.get(f.fault_id)
            if cached is None or cached[0] is not f:
                cached = self._msgs[f.fault_id] = (f, fault_to_msg(f))
            msgs.append(cached[1])
        if len(self._msgs) > len(msgs):
            live = {m.fault_id for m in msgs}
            self._msgs = {k: v for k, v in self._msgs.items() if k in live}
        return msgs

    def _publish_set(self) -> None:
        self._set_pub.publish(fault_set_msg(self._fault_msgs(), self.schedule.revision, self.now_ns(),
                                            self.get_parameter("frame_id").value))

    def _event(self, name: str, fault: Any, detail: str = "", t_ns: int | None = None,
               fault_id: str | None = None) -> None:
        m = event_msg(name, self.now_ns() if t_ns is None else t_ns, fault, cap_reason(detail), fault_id)
        m.header.frame_id = self.get_parameter("frame_id").value
        self._event_pub.publish(m)

    def _armed(self, f: FaultCase) -> None:
        """A new fault: state armed, evaluated at the next tick (its onset may already be past)."""
        self._states[f.fault_id] = "armed"
        self._queue.push(f.fault_id, self._last_tick_ns)
        if hasattr(self, "_timer"):  # (not yet while the constructor loads its campaign)
            self._rearm(self._tick_ns)

    def _rearm(self, period_ns: int) -> None:
        """The next tick ``period_ns`` from now (rcl applies a new period from the next reset)."""
        if self._timer.timer_period_ns != period_ns:
            self._timer.timer_period_ns = period_ns
        self._timer.reset()

    def _sleep_ns(self, now_ns: int) -> int:
        """How long the timer may sleep after a tick at ``now_ns``: until the earliest due transition,
        within [tick_period_s, IDLE_PERIOD_S]."""
        nxt = self._queue.next_ns()
        wait = IDLE_PERIOD_NS if nxt is None else nxt - now_ns
        return min(max(wait, self._tick_ns), max(IDLE_PERIOD_NS, self._tick_ns))

    def _forget(self, f: FaultCase) -> None:
        self._states.pop(f.fault_id, None)
        self._queue.discard(f.fault_id)

    def _tick(self) -> None:
        now = self.now_ns()
        if now < self._last_tick_ns:  # sim time went back (a new run): every fault may have changed
            due = [f.fault_id for f in self.schedule.faults]
        else:
            due = self._queue.due(now)
        pending: list[tuple[int, int, str, FaultCase, str]] = []
        for fid in due:
            f = self.schedule.get(fid)
            if f is None:
                continue
            try:
                state, events = tick_events(f, self._states.get(fid, "armed"), self._last_tick_ns, now)
                nxt = next_transition_ns(f, now)
            except Exception as exc:  # a value that slipped through validation: drop it from the timer
                self.dropped += 1
                self._queue.discard(fid)
                self.get_logger().error(cap_reason(f"fault {shown(fid, 40)} no longer ticked "
                                                   f"({self.dropped} so far): {type(exc).__name__}: {exc}"))
                continue
            self._states[fid] = state
            if events:
                pos = self.schedule.position(fid)  # O(1): an idle tick touches no other fault
                pending.extend((t, pos, name, f, detail) for t, name, detail in events)
            self._queue.push(fid, nxt)
        # events of one tick in time order, ties in schedule order (as hil_faults.models.schedule.fault_events)
        for t, _, name, f, detail in sorted(pending, key=lambda e: (e[0], e[1])):
            self._event(name, f, detail, t)
        self._last_tick_ns = now
        self._rearm(self._sleep_ns(now))

    # -- services (never raise) --------------------------------------------------------------
    def _reject(self, detail: str, fault: Any = None, fault_id: str = "") -> None:
        detail = cap_reason(detail)
        if isinstance(fault, FaultCaseMsg):
            fault = bounded_copy(fault)
        self.get_logger().warning(f"rejected: {detail}")
        try:
            self._event("rejected", fault, detail, fault_id=cap_reason(fault_id, MAX_ID_BYTES))
        except Exception:  # noqa: BLE001 - a request field the event message cannot carry
            self._event("rejected", None, detail, fault_id="")

    def _on_inject(self, req: InjectFault.Request, resp: InjectFault.Response) -> InjectFault.Response:
        try:
            f = self.schedule.inject(fault_from_msg(req.fault), self.now_s(), bool(req.relative_onset))
        except FaultError as exc:
            resp.accepted, resp.reason = False, cap_reason(str(exc))
            self._reject(resp.reason, req.fault, req.fault.fault_id)
            return resp
        except Exception as exc:  # never into the executor
            resp.accepted, resp.reason = False, cap_reason(f"internal error: {type(exc).__name__}: {exc}")
            self._reject(resp.reason, req.fault, req.fault.fault_id)
            return resp
        resp.accepted, resp.fault_id = True, f.fault_id
        self._armed(f)
        self._event("armed", f, "injected")
        self._publish_set()
        return resp

    def _on_clear(self, req: ClearFault.Request, resp: ClearFault.Response) -> ClearFault.Response:
        try:
            removed = self.schedule.clear(req.fault_id, bool(req.all))
        except FaultError as exc:
            resp.accepted, resp.cleared, resp.reason = False, 0, cap_reason(str(exc))
            self._reject(resp.reason, None, req.fault_id)
            return resp
        for f in removed:
            self._forget(f)
            self._event("cleared", f, "cleared by request")
        resp.accepted, resp.cleared = True, len(removed)
        if removed:
            self._publish_set()
        return resp

    def _on_list(self, req: ListFaults.Request, resp: ListFaults.Response) -> ListFaults.Response:
        now = self.now_ns()
        faults = self.schedule.faults
        resp.faults = self._fault_msgs()
        resp.states = [f.state_at(now) for f in faults]
        return resp

    def _on_load(self, req: LoadCampaign.Request, resp: LoadCampaign.Response) -> LoadCampaign.Response:
        try:
            if bool(req.path) == bool(req.yaml_text):
                raise FaultError("field 'path'/'yaml_text': give exactly one of them", field="path")
            auto_ids: set[str] = set()
            if req.path:
                p = resolve_campaign_path(req.path, self.campaign_roots)
                try:
                    text = p.read_text(encoding="utf-8")
                except (OSError, UnicodeDecodeError) as exc:  # never the bytes themselves
                    why = "not UTF-8 text" if isinstance(exc, UnicodeDecodeError) else (exc.strerror or "unreadable")
                    raise FaultError(f"field 'path': {shown(req.path, 80)}: {why}", field="path") from None
                faults, targets = parse_fault_source(text, source=p.name, base_dir=p.parent,
                                                     targets=self.schedule.targets, roots=self.campaign_roots,
                                                     auto_ids=auto_ids)
            else:
                faults, targets = parse_fault_source(req.yaml_text, source="<yaml_text>",
                                                     targets=self.schedule.targets, roots=self.campaign_roots,
                                                     auto_ids=auto_ids)
            added, removed, unchanged = self.schedule.load(faults, self.now_s(), bool(req.replace), targets,
                                                           auto_ids=auto_ids)
        except FaultError as exc:
            resp.accepted, resp.reason = False, cap_reason(str(exc))
            self._reject(resp.reason)
            return resp
        except Exception as exc:
            resp.accepted, resp.reason = False, cap_reason(f"internal error: {type(exc).__name__}: {exc}")
            self._reject(resp.reason)
            return resp
        for f in removed:
            self._forget(f)
            self._event("cleared", f, "replaced by load_campaign")
        for f in added:
            self._armed(f)
            self._event("armed", f, "loaded")
        loaded = {f.fault_id for f in added + unchanged}  # unchanged: already scheduled as loaded
        resp.accepted = True
        resp.fault_ids = [f.fault_id for f in self.schedule.faults if f.fault_id in loaded]
        if added or removed:
            self._publish_set()
        return resp


def main(args: list[str] | None = None) -> int:
    return run_node(FaultInjector, args, errors=(FaultError,))


if __name__ == "__main__":
    sys.exit(main())
