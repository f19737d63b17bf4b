"""``px4_failure.execute``'s three injector calls over the fault_injector's services.

One place builds the ListFaults / InjectFault (``relative_onset``: onset = the injector's now) /
ClearFault requests of PX4's failure command, for both of its front ends: the bridge's MAVLink
server (from a worker thread) and ``hil fault px4``. ``call(srv_type, name, request)`` is the
caller's blocking service call (it raises on a timeout).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from hil_faults.conversions import fault_to_msg
from hil_faults.models.fault import FaultCase
from hil_msgs.srv import ClearFault, InjectFault, ListFaults

__all__ = ["SERVICES", "injector_calls"]

SERVICES = {ListFaults: "/hil/faults/list", InjectFault: "/hil/faults/inject", ClearFault: "/hil/faults/clear"}


def injector_calls(call: Callable[[Any, str, Any], Any]) -> tuple[
        Callable[[], list[str]], Callable[[FaultCase], tuple[bool, str]], Callable[[str], tuple[bool, str]]]:
    """(list_ids, inject, clear) for ``px4_failure.execute`` through ``call``."""
    def list_ids() -> list[str]:
        return [m.fault_id for m in call(ListFaults, SERVICES[ListFaults], ListFaults.Request()).faults]

    def inject(f: FaultCase) -> tuple[bool, str]:
        r = call(InjectFault, SERVICES[InjectFault], InjectFault.Request(fault=fault_to_msg(f), relative_onset=True))
        return bool(r.accepted), r.fault_id if r.accepted else r.reason

    def clear(fault_id: str) -> tuple[bool, str]:
        r = call(ClearFault, SERVICES[ClearFault], ClearFault.Request(fault_id=fault_id))
        return bool(r.accepted), r.reason

    return list_ids, inject, clear
