"""The campaign's faults in the bag: ``/hil/faults/set`` and ``/hil/faults/events``, as fault_injector publishes them.

``/hil/faults/set`` is the campaign's FaultSet (revision 1, at t = 0); ``/hil/faults/events`` has
``armed`` at 0, ``active`` at each onset, ``inactive`` at each window end, and for intermittent
faults an event at every switch (:func:`fault_events`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from hil_campaigns.bag import QOS_LATCHED, BagWriter, blank
from hil_campaigns.campaign import Campaign
from hil_faults.models.fault import FaultCase

__all__ = ["fault_events", "stamp_msg", "write_faults"]


def fault_msg(f: FaultCase) -> Any:
    """``hil_msgs/FaultCase`` of ``f`` (a typestore message)."""
    return blank("hil_msgs/msg/FaultCase", fault_id=f.fault_id, target=f.target, quantity=f.quantity,
                 axes_mask=int(f.axes_mask), layer=f.layer, mode=f.mode, magnitude=float(f.magnitude),
                 param_keys=list(f.params.keys()), param_values=np.array([float(v) for v in f.params.values()]),
                 profile=f.profile, profile_time_s=float(f.profile_time_s), onset_s=float(f.onset_s),
                 duration_s=float(f.duration_s), intermittency=f.intermittency, period_s=float(f.period_s),
                 duty=float(f.duty), rate_hz=float(f.rate_hz), seed=int(f.seed))


def stamp_msg(t_ns: int, store: Any = None) -> Any:
    """``builtin_interfaces/Time`` of ``t_ns`` (a typestore message; negative times clamp to 0)."""
    t = max(int(t_ns), 0)
    return blank("builtin_interfaces/msg/Time", store, sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)


_EVENT_CODES = {"armed": 0, "active": 1, "inactive": 2, "cleared": 3, "rejected": 4}


def fault_events(faults: Sequence[FaultCase], end_ns: int, *, armed_detail: str,
                 grid_ns: int = 1_000_000) -> list[tuple[int, str, FaultCase, str]]:
    """The fault_injector's events for a run of ``end_ns``: ``(t_ns, event, fault, detail)`` sorted.

    ``armed`` at 0 for every fault, then per fault its transitions before ``end_ns``: ``active``
    (``window open`` at the onset, ``intermittency on``), ``inactive`` (``intermittency off``,
    ``window closed`` at the end). Intermittency switches are found on a ``grid_ns`` grid and refined
    to the nanosecond by bisection (the node's rule), so switches closer than ``grid_ns`` merge.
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
        state = False
        prev_t = onset - 1
        first = True
        for k in np.flatnonzero(np.diff(np.concatenate(([False], act))) != 0):
            new = bool(act[k])
            lo, hi = (int(t[k - 1]) if k > 0 else prev_t), int(t[k])
            ts = _switch(f, lo, hi, new)
            detail = ("window open" if first else "intermittency on") if new else "intermittency off"
            out.append((ts, i, "active" if new else "inactive", f, detail))
            first = first and not new
            state = new
        if end is not None and end < end_ns:
            if first:  # never active inside its window: the node still reports it opened
                out.append((onset, i, "active", f, "window open"))
            out.append((end, i, "inactive", f, "window closed"))
        _ = state
    out.sort(key=lambda e: (e[0], e[1]))
    return [(t, name, f, detail) for t, _, name, f, detail in out]


def _switch(f: FaultCase, lo_ns: int, hi_ns: int, new_active: bool) -> int:
    if new_active and lo_ns < f.onset_ns <= hi_ns and bool(f.active([f.onset_ns])[0]):
        return f.onset_ns
    while hi_ns - lo_ns > 1:
        mid = (lo_ns + hi_ns) // 2
        if bool(f.active([mid])[0]) == new_active:
            hi_ns = mid
        else:
            lo_ns = mid
    return hi_ns


def write_faults(bag: BagWriter, c: Campaign, end_ns: int) -> None:
    """The FaultSet and the FaultEvents of a run of ``c`` that ends at ``end_ns``."""
    bag.add_topic("/hil/faults/set", "hil_msgs/msg/FaultSet", qos=QOS_LATCHED)
    bag.add_topic("/hil/faults/events", "hil_msgs/msg/FaultEvent")
    events = fault_events(c.faults, end_ns, armed_detail=f"from campaign {c.name}")
    for t, name, f, detail in [e for e in events if e[1] == "armed"]:
        bag.write("/hil/faults/events", t, blank(
            "hil_msgs/msg/FaultEvent", header=blank("std_msgs/msg/Header", stamp=stamp_msg(t)), t_ns=t,
            event=_EVENT_CODES[name], fault_id=f.fault_id, detail=detail, fault=fault_msg(f)))
    bag.write("/hil/faults/set", 0, blank("hil_msgs/msg/FaultSet", header=blank("std_msgs/msg/Header"),
                                          revision=1, faults=[fault_msg(f) for f in c.faults]))
    for t, name, f, detail in [e for e in events if e[1] != "armed"]:
        bag.write("/hil/faults/events", t, blank(
            "hil_msgs/msg/FaultEvent", header=blank("std_msgs/msg/Header", stamp=stamp_msg(t)), t_ns=t,
            event=_EVENT_CODES[name], fault_id=f.fault_id, detail=detail, fault=fault_msg(f)))


