"""fault_injector: holds the scheduled faults, serves inject/clear/list/load_campaign, publishes them.

The node is the one authority on which faults exist. It never applies a fault itself: it publishes
the whole set latched on ``/hil/faults/set`` (reliable, transient local, depth 1, ``revision`` +1 on
every change) and the sensor nodes and the bridge apply the faults aimed at them at the samples
whose stamps fall in the window, so onset is sample-exact however late the set arrives.

Every request is validated completely before anything changes (``FaultSchedule``): a refused
request (unknown target or mode, NaN/inf, negative duration, magnitude out of range, onset in the
past when ``forbid_past_onset``, unknown or duplicate id, bad campaign file) returns
``accepted=False`` with a reason naming the field and the allowed values, publishes a ``rejected``
FaultEvent, and leaves the schedule untouched. A timer on the node clock (sim time with
``use_sim_time``) publishes ``active``/``inactive`` events when a window opens or closes; their
``t_ns`` is the exact transition time (onset, end, or the intermittency switch found by bisection).
Services sit in their own callback group so they never wait behind the timer.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hil_common.qos import QOS_EVENTS, QOS_LATCHED
from hil_common.rosenv import run_node
from hil_faults.conversions import event_msg, fault_from_msg, fault_set_msg, fault_to_msg
from hil_faults.errors import FaultError
from hil_faults.models import catalog
from hil_faults.models.fault import FaultCase
from hil_faults.models.faultlist import load_fault_file, parse_fault_source
from hil_msgs.msg import FaultEvent, FaultSet
from hil_msgs.srv import ClearFault, InjectFault, ListFaults, LoadCampaign

__all__ = ["FaultInjector", "FaultSchedule", "main", "parse_targets"]

TIME_BASES = ("sim", "start")
S = 1_000_000_000


def parse_targets(items: Iterable[str]) -> dict[str, str]:
    """``['imu0', 'ext:mag']`` -> {'imu0': 'imu', 'ext': 'mag'}; FaultError naming a bad entry."""
    out: dict[str, str] = {}
    for item in items:
        name, _, kind = str(item).partition(":")
        kind = kind or (catalog.kind_of_target(name) or "")
        if not name or kind not in catalog.SENSOR_KINDS:
            raise FaultError(f"field 'targets': entry {item!r} needs a kind: name a sensor <kind><n> "
                             f"or give name:kind with kind in {catalog.allowed(catalog.SENSOR_KINDS)}",
                             field="targets")
        out[name] = kind
    return out


class FaultSchedule:
    """The injector's fault list, with all-or-nothing changes (no ROS in here).

    targets: the known sensor instances (instance -> kind); None accepts any ``<kind><n>`` name.
    """

    def __init__(self, targets: Mapping[str, str] | None = None, forbid_past_onset: bool = True) -> None:
        self.targets = dict(targets) if targets else None
        self.forbid_past_onset = forbid_past_onset
        self._faults: dict[str, FaultCase] = {}
        self._next = 1
        self.revision = 0

    @property
    def faults(self) -> tuple[FaultCase, ...]:
        return tuple(self._faults.values())

    def _check(self, f: FaultCase, now_s: float, taken: set[str], targets: Mapping[str, str] | None) -> None:
        if targets is None and f.target and catalog.kind_of_target(f.target) is None:
            raise FaultError(f"fault field 'target': unknown target {f.target!r}; allowed: names <kind><n> "
                             f"with kind in {catalog.allowed(catalog.SENSOR_KINDS)} (or set the targets "
                             "parameter)", field="target")
        f.validate(targets=targets, now_s=now_s if self.forbid_past_onset else None)
        if f.fault_id in taken:
            raise FaultError(f"fault field 'fault_id': id {f.fault_id!r} is already scheduled; clear it first "
                             "or leave fault_id empty for a new one", field="fault_id")

    def _new_id(self, f: FaultCase, taken: set[str]) -> str:
        while True:
            fid = f"i{self._next}-{f.mode or 'fault'}"
            self._next += 1
            if fid not in taken:
                return fid

    def inject(self, f: FaultCase, now_s: float, relative_onset: bool = False) -> FaultCase:
        """Validate and add one fault; returns it with its id. FaultError changes nothing."""
        if relative_onset:
            f = f.replace(onset_s=f.onset_s + now_s)
        taken = set(self._faults)
        self._check(f, now_s, taken, self.targets)
        if not f.fault_id:
            f = f.with_id(self._new_id(f, taken))
        self._faults[f.fault_id] = f
        self.revision += 1
        return f

    def load(self, faults: Iterable[FaultCase], now_s: float, replace: bool,
             targets: Mapping[str, str] | None = None) -> tuple[list[FaultCase], list[FaultCase]]:
        """Add faults all or nothing: (added, removed). targets: extra known targets (a campaign's)."""
        known = None if self.targets is None and targets is None else {**(self.targets or {}), **(targets or {})}
        taken = set() if replace else set(self._faults)
        added: list[FaultCase] = []
        for i, f in enumerate(faults):
            try:
                self._check(f, now_s, taken, known)
            except FaultError as exc:
                raise FaultError(f"faults[{i}] ({f.fault_id or f.mode}): {exc}", field=exc.field) from None
            if not f.fault_id:
                f = f.with_id(self._new_id(f, taken))
            taken.add(f.fault_id)
            added.append(f)
        removed = list(self._faults.values()) if replace else []
        if replace:
            self._faults.clear()
        if targets:
            self.targets = known
        for f in added:
            self._faults[f.fault_id] = f
        self.revision += 1
        return added, removed

    def clear(self, fault_id: str = "", all_faults: bool = False) -> list[FaultCase]:
        """Remove one fault or all; FaultError for an unknown id (nothing changes)."""
        if all_faults:
            removed = list(self._faults.values())
            self._faults.clear()
        else:
            if not fault_id:
                raise FaultError("field 'fault_id': give a fault id or set all=true", field="fault_id")
            if fault_id not in self._faults:
                raise FaultError(f"field 'fault_id': unknown fault id {fault_id!r}; allowed: "
                                 f"{catalog.allowed(self._faults) or '(no faults scheduled)'}", field="fault_id")
            removed = [self._faults.pop(fault_id)]
        if removed:
            self.revision += 1
        return removed


def _switch_time(f: FaultCase, lo_ns: int, hi_ns: int, new_active: bool) -> int:
    """A t in (lo, hi] where f.active switches to new_active: the onset if it lies there, else by
    bisection (assuming active(lo) != new_active == active(hi); with several switches in between
    it finds one of them)."""
    onset = f.onset_ns
    if new_active and lo_ns < onset <= hi_ns and bool(f.active([onset])[0]):
        return onset
    while hi_ns - lo_ns > 1:
        mid = (lo_ns + hi_ns) // 2
        if bool(f.active([mid])[0]) == new_active:
            hi_ns = mid
        else:
            lo_ns = mid
    return hi_ns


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
            added, _ = self.schedule.load(faults, self.now_s(), replace=True, targets=targets)
            for f in added:
                self._event("armed", f, f"from campaign {name}")
            self.get_logger().info(f"campaign {name}: {len(added)} faults scheduled")
        self._publish_set()
        self.create_timer(float(self.get_parameter("tick_period_s").value), self._tick,
                          callback_group=self._tick_group)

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
    def _publish_set(self) -> None:
        frame = self.get_parameter("frame_id").value
        self._set_pub.publish(fault_set_msg(self.schedule.faults, self.schedule.revision, self.now_ns(), frame))

    def _event(self, name: str, fault: Any, detail: str = "", t_ns: int | None = None,
               fault_id: str | None = None) -> None:
        m = event_msg(name, self.now_ns() if t_ns is None else t_ns, fault, detail, fault_id)
        m.header.frame_id = self.get_parameter("frame_id").value
        self._event_pub.publish(m)

    def _tick(self) -> None:
        now = self.now_ns()
        lo = self._last_tick_ns
        for f in self.schedule.faults:
            state = f.state_at(now)
            prev = self._states.get(f.fault_id, "armed")
            if state == prev:
                continue
            self._states[f.fault_id] = state
            if state == "active":
                t = _switch_time(f, lo, now, True) if lo < now else now
                self._event("active", f, "window open" if prev == "armed" else "intermittency on", t)
            elif state in ("inactive", "expired"):
                if prev == "armed":  # the window opened and the fault switched off within one tick
                    self._event("active", f, "window open", f.onset_ns)
                    lo = max(lo, f.onset_ns)
                if state == "expired" and f.end_ns is not None:
                    self._event("inactive", f, "window closed", f.end_ns)
                else:
                    t = _switch_time(f, lo, now, False) if lo < now else now
                    self._event("inactive", f, "intermittency off", t)
                lo = self._last_tick_ns
            else:  # armed again: the clock went back (a new run)
                self._event("armed", f, "sim time went back before the onset")
        self._last_tick_ns = now

    # -- services (never raise) --------------------------------------------------------------
    def _reject(self, detail: str, fault: Any = None, fault_id: str = "") -> None:
        self.get_logger().warning(f"rejected: {detail}")
        self._event("rejected", fault, detail, fault_id=fault_id)

    def _on_inject(self, req: InjectFault.Request, resp: InjectFault.Response) -> InjectFault.Response:
        try:
            f = self.schedule.inject(fault_from_msg(req.fault), self.now_s(), bool(req.relative_onset))
        except FaultError as exc:
            resp.accepted, resp.reason = False, str(exc)
            self._reject(str(exc), req.fault, req.fault.fault_id)
            return resp
        except Exception as exc:  # never into the executor
            resp.accepted, resp.reason = False, f"internal error: {type(exc).__name__}: {exc}"
            self._reject(resp.reason, req.fault, req.fault.fault_id)
            return resp
        resp.accepted, resp.fault_id = True, f.fault_id
        self._states[f.fault_id] = "armed"
        self._event("armed", f, "injected")
        self._publish_set()
        return resp

    def _on_clear(self, req: ClearFault.Request, resp: ClearFault.Response) -> ClearFault.Response:
        try:
            removed = self.schedule.clear(req.fault_id, bool(req.all))
        except FaultError as exc:
            resp.accepted, resp.cleared, resp.reason = False, 0, str(exc)
            self._reject(str(exc), None, req.fault_id)
            return resp
        for f in removed:
            self._states.pop(f.fault_id, None)
            self._event("cleared", f, "cleared by request")
        resp.accepted, resp.cleared = True, len(removed)
        if removed:
            self._publish_set()
        return resp

    def _on_list(self, req: ListFaults.Request, resp: ListFaults.Response) -> ListFaults.Response:
        now = self.now_ns()
        faults = self.schedule.faults
        resp.faults = [fault_to_msg(f) for f in faults]
        resp.states = [f.state_at(now) for f in faults]
        return resp

    def _on_load(self, req: LoadCampaign.Request, resp: LoadCampaign.Response) -> LoadCampaign.Response:
        try:
            if bool(req.path) == bool(req.yaml_text):
                raise FaultError("field 'path'/'yaml_text': give exactly one of them", field="path")
            if req.path:
                p = Path(req.path)
                if not p.is_file():
                    raise FaultError(f"field 'path': campaign file {req.path!r} not found", field="path")
                faults, targets = parse_fault_source(p.read_text(), source=str(p), base_dir=p.parent,
                                                     targets=self.schedule.targets)
            else:
                faults, targets = parse_fault_source(req.yaml_text, source="<yaml_text>",
                                                     targets=self.schedule.targets)
            added, removed = self.schedule.load(faults, self.now_s(), bool(req.replace), targets)
        except FaultError as exc:
            resp.accepted, resp.reason = False, str(exc)
            self._reject(str(exc))
            return resp
        except Exception as exc:
            resp.accepted, resp.reason = False, f"internal error: {type(exc).__name__}: {exc}"
            self._reject(resp.reason)
            return resp
        for f in removed:
            self._states.pop(f.fault_id, None)
            self._event("cleared", f, "replaced by load_campaign")
        for f in added:
            self._states[f.fault_id] = "armed"
            self._event("armed", f, "loaded")
        resp.accepted, resp.fault_ids = True, [f.fault_id for f in added]
        self._publish_set()
        return resp


def main(args: list[str] | None = None) -> int:
    return run_node(FaultInjector, args, errors=(FaultError,))


if __name__ == "__main__":
    sys.exit(main())
