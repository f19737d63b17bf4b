"""The campaign's faults in the bag: ``/hil/faults/set`` and ``/hil/faults/events``, as fault_injector publishes them.

``/hil/faults/set`` is the campaign's FaultSet (revision 1, at t = 0); ``/hil/faults/events`` has
``armed`` at 0, ``active`` at each onset, ``inactive`` at each window end, and for intermittent
faults an event at every switch (``hil_faults.models.schedule.fault_events``: the node's switch search).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hil_campaigns.bag import QOS_LATCHED, BagWriter, blank, header_msg
from hil_campaigns.campaign import Campaign
from hil_faults.conversions import EVENTS
from hil_faults.models.fault import FaultCase
from hil_faults.models.schedule import fault_events

__all__ = ["fault_events", "write_faults"]


def fault_msg(f: FaultCase) -> Any:
    """``hil_msgs/FaultCase`` of ``f`` (a typestore message)."""
    return blank("hil_msgs/msg/FaultCase", fault_id=f.fault_id, target=f.target, quantity=f.quantity,
                 axes_mask=int(f.axes_mask), layer=f.layer, mode=f.mode, magnitude=float(f.magnitude),
                 param_keys=list(f.params.keys()), param_values=np.array([float(v) for v in f.params.values()]),
                 profile=f.profile, profile_time_s=float(f.profile_time_s), onset_s=float(f.onset_s),
                 duration_s=float(f.duration_s), intermittency=f.intermittency, period_s=float(f.period_s),
                 duty=float(f.duty), rate_hz=float(f.rate_hz), seed=int(f.seed))


def write_faults(bag: BagWriter, c: Campaign, end_ns: int) -> None:
    """The FaultSet and the FaultEvents of a run of ``c`` that ends at ``end_ns``."""
    bag.add_topic("/hil/faults/set", "hil_msgs/msg/FaultSet", qos=QOS_LATCHED)
    bag.add_topic("/hil/faults/events", "hil_msgs/msg/FaultEvent")
    events = fault_events(c.faults, end_ns, armed_detail=f"from campaign {c.name}")

    def write_events(which: list[tuple[int, str, FaultCase, str]]) -> None:
        for t, name, f, detail in which:
            bag.write("/hil/faults/events", t, blank(
                "hil_msgs/msg/FaultEvent", header=header_msg(t), t_ns=t,
                event=EVENTS[name], fault_id=f.fault_id, detail=detail, fault=fault_msg(f)))

    write_events([e for e in events if e[1] == "armed"])  # the injector arms the faults, then publishes the set
    bag.write("/hil/faults/set", 0, blank("hil_msgs/msg/FaultSet", header=blank("std_msgs/msg/Header"),
                                          revision=1, faults=[fault_msg(f) for f in c.faults]))
    write_events([e for e in events if e[1] != "armed"])
