"""The fault schedule (pure, no ROS): the injector's fault list and when each fault switches.

``FaultSchedule`` holds the scheduled faults with all-or-nothing changes (a refused request changes
nothing). The transitions of a fault are found here once, for both users: fault_injector's timer
(:func:`tick_events`: what changed between two ticks) and the offline runner (:func:`fault_events`:
every event of a whole run). Both take sim time as integer nanoseconds and refine an
intermittency switch to the nanosecond with the one bisection, :func:`switch_time`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from hil_faults.errors import FaultError
from hil_faults.models import catalog
from hil_faults.models.fault import FaultCase

__all__ = ["FaultSchedule", "fault_events", "parse_targets", "switch_time", "tick_events"]

Event = tuple[int, str, str]
"""``(t_ns, event, detail)``: ``event`` one of armed, active, inactive."""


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


def switch_time(f: FaultCase, lo_ns: int, hi_ns: int, new_active: bool) -> int:
    """A t in (lo, hi] where ``f.active`` switches to ``new_active``: the onset if it lies there, else by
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


def tick_events(f: FaultCase, prev_state: str, lo_ns: int, now_ns: int) -> tuple[str, list[Event]]:
    """``(state at now_ns, events)`` of ``f`` between a tick at ``lo_ns`` (state ``prev_state``) and ``now_ns``.

    One state change per tick: ``active`` (``window open`` from armed, else ``intermittency on``) or
    ``inactive`` (``intermittency off``; ``window closed`` at the end, preceded by the ``window
    open`` the tick missed when the window opened and closed between two ticks), each at the exact
    transition time; ``armed`` at ``now_ns`` when sim time went back before the onset (a new run).
    """
    state = f.state_at(now_ns)
    if state == prev_state:
        return state, []
    events: list[Event] = []
    if state == "active":
        t = switch_time(f, lo_ns, now_ns, True) if lo_ns < now_ns else now_ns
        events.append((t, "active", "window open" if prev_state == "armed" else "intermittency on"))
    elif state in ("inactive", "expired"):
        lo = lo_ns
        if prev_state == "armed":  # the window opened and the fault switched off within one tick
            events.append((f.onset_ns, "active", "window open"))
            lo = max(lo, f.onset_ns)
        if state == "expired" and f.end_ns is not None:
            events.append((f.end_ns, "inactive", "window closed"))
        else:
            t = switch_time(f, lo, now_ns, False) if lo < now_ns else now_ns
            events.append((t, "inactive", "intermittency off"))
    else:  # armed again: the clock went back (a new run)
        events.append((now_ns, "armed", "sim time went back before the onset"))
    return state, events


def fault_events(faults: Sequence[FaultCase], end_ns: int, *, armed_detail: str,
                 grid_ns: int = 1_000_000) -> list[tuple[int, str, FaultCase, str]]:
    """The fault_injector's events for a run of ``end_ns``: ``(t_ns, event, fault, detail)`` sorted.

    ``armed`` at 0 for every fault, then per fault its transitions before ``end_ns``: ``active``
    (``window open`` at the onset, ``intermittency on``), ``inactive`` (``intermittency off``,
    ``window closed`` at the end). Intermittency switches are found on a ``grid_ns`` grid and refined
    to the nanosecond by :func:`switch_time` (the node's rule), so switches closer than ``grid_ns`` merge.
    """
    out: list[tuple[int, int, str, FaultCase, str]] = []
    for i, f in enumerate(faults):
        out.append((0, i, "armed", f, armed_detail))
        onset = f.onset_ns
        if onset >= end_ns:
            continue
        end = f.end_ns
        stop = min(end, end_ns) if end is not None else end_ns
        if f.intermittency in ("", "none"):
            out.append((onset, i, "active", f, "window open"))
            if end is not None and end < end_ns:
                out.append((end, i, "inactive", f, "window closed"))
            continue
        t = np.arange(onset, stop, grid_ns, dtype=np.int64)
        act = f.active(t)
        first = True
        for k in np.flatnonzero(np.diff(np.concatenate(([False], act))) != 0):
            new = bool(act[k])
            lo, hi = (int(t[k - 1]) if k > 0 else onset - 1), int(t[k])
            detail = ("window open" if first else "intermittency on") if new else "intermittency off"
            out.append((switch_time(f, lo, hi, new), i, "active" if new else "inactive", f, detail))
            first = first and not new
        if end is not None and end < end_ns:
            if first:  # never active inside its window: the node still reports it opened
                out.append((onset, i, "active", f, "window open"))
            out.append((end, i, "inactive", f, "window closed"))
    out.sort(key=lambda e: (e[0], e[1]))
    return [(t, name, f, detail) for t, _, name, f, detail in out]
