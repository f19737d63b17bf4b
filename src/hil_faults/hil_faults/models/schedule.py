"""The fault schedule (pure, no ROS): the injector's fault list and when each fault switches.

``FaultSchedule`` holds the scheduled faults with all-or-nothing changes (a refused request changes
nothing). The transitions of a fault are found here once, for both users: fault_injector's timer
(:func:`tick_events`: what changed between two ticks) and the offline runner (:func:`fault_events`:
every event of a whole run). Both take sim time as integer nanoseconds and refine an
intermittency switch to the nanosecond with the one bisection, :func:`switch_time`.

The timer scales with the number of faults by looking only at faults whose next transition is due:
:func:`next_transition_ns` gives, for a fault and a time, the earliest time after it at which the
fault's state can change (onset, end, the next periodic edge, the next random switch), and
:class:`TickQueue` keeps the faults in a heap by that time (O(log n) per change, nothing per idle tick).

Loading is idempotent: a loaded fault whose id is already scheduled with the same content is
reported as scheduled and left alone (its events are not repeated), so loading one campaign twice
is not an error; an id-less fault (``auto_ids``) whose derived id is taken by a different fault gets
an id with a content hash (``f1-bias-3fa2c1``), so the same file loads to the same ids every time;
a given id taken by a different fault is refused.
"""

from __future__ import annotations

import hashlib
import heapq
import itertools
from collections.abc import Container, Iterable, Mapping, Sequence

import numpy as np

from hil_faults.errors import FaultError
from hil_faults.models import catalog, profile
from hil_faults.models.fault import FaultCase, shown

__all__ = ["FaultSchedule", "TickQueue", "content_id", "fault_events", "next_transition_ns", "parse_targets",
           "switch_time", "tick_events"]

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
        self._pos: dict[str, int] = {}  # fault id -> insertion index (ascending in schedule order)
        self._pos_next = 0
        self._next = 1
        self.revision = 0

    @property
    def faults(self) -> tuple[FaultCase, ...]:
        return tuple(self._faults.values())

    def get(self, fault_id: str) -> FaultCase | None:
        return self._faults.get(fault_id)

    def position(self, fault_id: str) -> int:
        """A sort key of a scheduled fault that follows the order of ``faults`` (O(1)); 0 when unknown."""
        return self._pos.get(fault_id, 0)

    def _put(self, f: FaultCase) -> None:
        self._faults[f.fault_id] = f
        self._pos[f.fault_id] = self._pos_next
        self._pos_next += 1

    def __len__(self) -> int:
        return len(self._faults)

    def _check(self, f: FaultCase, now_s: float, taken: Container[str],
               targets: Mapping[str, str] | None) -> None:
        if targets is None and f.target and catalog.kind_of_target(f.target) is None:
            raise FaultError(f"fault field 'target': unknown target {f.target!r}; allowed: names <kind><n> "
                             f"with kind in {catalog.allowed(catalog.SENSOR_KINDS)} (or set the targets "
                             "parameter)", field="target")
        f.validate(targets=targets, now_s=now_s if self.forbid_past_onset else None)
        if f.fault_id in taken:
            raise FaultError(f"fault field 'fault_id': id {shown(f.fault_id)} is already scheduled; clear it first "
                             "or leave fault_id empty for a new one", field="fault_id")

    def _new_id(self, f: FaultCase, taken: Container[str]) -> str:
        while True:
            fid = f"i{self._next}-{f.mode or 'fault'}"
            self._next += 1
            if fid not in taken:
                return fid

    def inject(self, f: FaultCase, now_s: float, relative_onset: bool = False) -> FaultCase:
        """Validate and add one fault; returns it with its id. FaultError changes nothing."""
        if relative_onset:
            f = f.replace(onset_s=f.onset_s + now_s)
        self._check(f, now_s, self._faults, self.targets)
        if not f.fault_id:
            f = f.with_id(self._new_id(f, self._faults))
        self._put(f)
        self.revision += 1
        return f

    def load(self, faults: Iterable[FaultCase], now_s: float, replace: bool,
             targets: Mapping[str, str] | None = None, auto_ids: Container[str] = ()
             ) -> tuple[list[FaultCase], list[FaultCase], list[FaultCase]]:
        """Add faults all or nothing: (added, removed, unchanged). targets: extra known targets (a
        campaign's). A fault equal to the scheduled one of its id is ``unchanged`` (kept as it is, no
        events), with or without ``replace``; ``replace`` removes the others. ``auto_ids`` are ids the
        loader derived (id-less faults): taken by a different fault (without ``replace``), such an id
        gets a content hash (:func:`content_id`) instead of being refused."""
        known = None if self.targets is None and targets is None else {**(self.targets or {}), **(targets or {})}
        blocked: Container[str] = () if replace else self._faults
        taken: set[str] = set()
        order: list[FaultCase] = []
        added: list[FaultCase] = []
        unchanged: list[FaultCase] = []
        for i, f in enumerate(faults):
            old = self._faults.get(f.fault_id) if f.fault_id and f.fault_id not in taken else None
            if old is not None and old != f and not replace and f.fault_id in auto_ids:
                f = f.with_id(content_id(f))
                old = self._faults.get(f.fault_id) if f.fault_id not in taken else None
            if old is not None and old == f:
                taken.add(f.fault_id)
                unchanged.append(f)
                order.append(f)
                continue
            try:
                self._check(f, now_s, _Union(taken, blocked), known)
            except FaultError as exc:
                label = shown(f.fault_id or f.mode, 40) if isinstance(f.fault_id, str) else "?"
                raise FaultError(f"faults[{i}] ({label}): {exc}", field=exc.field) from None
            if not f.fault_id:
                f = f.with_id(self._new_id(f, _Union(taken, self._faults)))
            taken.add(f.fault_id)
            added.append(f)
            order.append(f)
        removed: list[FaultCase] = []
        if replace:
            keep = {f.fault_id for f in unchanged}
            removed = [f for f in self._faults.values() if f.fault_id not in keep]
            self._faults, self._pos = {}, {}
            for f in order:
                self._put(f)
        else:
            for f in added:
                self._put(f)
        if targets:
            self.targets = known
        if added or removed:
            self.revision += 1
        return added, removed, unchanged

    def clear(self, fault_id: str = "", all_faults: bool = False) -> list[FaultCase]:
        """Remove one fault or all; FaultError for an unknown id (nothing changes)."""
        if all_faults:
            removed = list(self._faults.values())
            self._faults.clear()
            self._pos.clear()
        else:
            if not fault_id:
                raise FaultError("field 'fault_id': give a fault id or set all=true", field="fault_id")
            if fault_id not in self._faults:
                raise FaultError(f"field 'fault_id': unknown fault id {fault_id!r}; allowed: "
                                 f"{catalog.allowed(self._faults) or '(no faults scheduled)'}", field="fault_id")
            removed = [self._faults.pop(fault_id)]
            del self._pos[fault_id]
        if removed:
            self.revision += 1
        return removed


class _Union:
    """``in`` over two containers (the ids taken by this load and the scheduled ones), no copy."""

    def __init__(self, a: Container[str], b: Container[str]) -> None:
        self.a, self.b = a, b

    def __contains__(self, key: object) -> bool:
        return key in self.a or key in self.b


def content_id(f: FaultCase) -> str:
    """``<id>-<6 hex>``: the fault's id with a hash of its content (every field but the id)."""
    body = repr(sorted((k, v) for k, v in f.to_dict(compact=False).items() if k != "fault_id"))
    return f"{f.fault_id or f.mode}-{hashlib.sha1(body.encode()).hexdigest()[:6]}"


_SCAN_BLOCKS = 64  # random intermittency: blocks searched for the next switch before a re-check


def next_transition_ns(f: FaultCase, after_ns: int) -> int | None:
    """The earliest time > ``after_ns`` at which ``f.state_at`` may differ from its state at
    ``after_ns`` (onset, end, a periodic edge, a random switch, or a re-check time when none is
    found nearby); None when it never changes again (expired, or permanent without intermittency).
    Never later than the true transition, so a timer that waits for it misses nothing."""
    onset, end = f.onset_ns, f.end_ns
    if after_ns < onset:
        return onset
    if end is not None and after_ns >= end:
        return None
    nxt = profile.next_switch_ns(f, after_ns, _SCAN_BLOCKS)  # None: the schedule never switches again
    if end is not None:
        nxt = end if nxt is None else min(nxt, end)
    return nxt


class TickQueue:
    """The faults by the time of their next transition (a heap with lazy deletion).

    ``due(now)`` pops the ids whose transition is at or before ``now``; the caller evaluates them
    and ``push``es them back with their next time. ``discard`` forgets a fault (cleared).
    """

    def __init__(self) -> None:
        self._heap: list[tuple[int, int, str]] = []
        self._when: dict[str, int] = {}
        self._seq = itertools.count()

    def __len__(self) -> int:
        return len(self._when)

    def push(self, fault_id: str, t_ns: int | None) -> None:
        if t_ns is None:
            self._when.pop(fault_id, None)
            return
        self._when[fault_id] = t_ns
        heapq.heappush(self._heap, (t_ns, next(self._seq), fault_id))
        if len(self._heap) > 4 * len(self._when) + 64:  # too many stale entries: rebuild
            self._heap = [(t, next(self._seq), i) for i, t in self._when.items()]
            heapq.heapify(self._heap)

    def discard(self, fault_id: str) -> None:
        self._when.pop(fault_id, None)

    def next_ns(self) -> int | None:
        while self._heap and self._when.get(self._heap[0][2]) != self._heap[0][0]:
            heapq.heappop(self._heap)
        return self._heap[0][0] if self._heap else None

    def due(self, now_ns: int) -> list[str]:
        out: list[str] = []
        while self._heap and self._heap[0][0] <= now_ns:
            t, _, fid = heapq.heappop(self._heap)
            if self._when.get(fid) == t:
                del self._when[fid]
                out.append(fid)
        return out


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
