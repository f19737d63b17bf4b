"""The one place where hil_faults data meets hil_msgs: FaultCase, FaultSet, FaultEvent.

``FaultCase`` (dataclass, ``params`` mapping) <-> ``hil_msgs/FaultCase`` (``param_keys`` and
``param_values`` arrays, same order, keys sorted on the way out). Conversion checks only the shape
(lengths, duplicate keys, integer ranges); the values are checked by ``FaultCase.validate``.
Sim time ``t_ns`` goes into ``header.stamp`` as seconds and nanoseconds.
"""

from __future__ import annotations

from collections.abc import Iterable

from hil_common.stamps import stamp_from_ns, stamp_to_ns
from hil_faults.errors import FaultError
from hil_faults.models.fault import FaultCase, Params
from hil_msgs.msg import FaultCase as FaultCaseMsg
from hil_msgs.msg import FaultEvent, FaultSet

__all__ = [
    "EVENTS",
    "event_code",
    "event_msg",
    "event_name",
    "fault_from_msg",
    "fault_set_msg",
    "fault_to_msg",
    "faults_from_set",
    "stamp_from_ns",
    "stamp_to_ns",
]

EVENTS: dict[str, int] = {
    "armed": FaultEvent.ARMED,
    "active": FaultEvent.ACTIVE,
    "inactive": FaultEvent.INACTIVE,
    "cleared": FaultEvent.CLEARED,
    "rejected": FaultEvent.REJECTED,
}
_EVENT_NAMES = {v: k for k, v in EVENTS.items()}


def fault_to_msg(f: FaultCase) -> FaultCaseMsg:
    """FaultCase -> hil_msgs/FaultCase (f is expected to be validated)."""
    m = FaultCaseMsg()
    m.fault_id = f.fault_id
    m.target = f.target
    m.quantity = f.quantity
    m.axes_mask = int(f.axes_mask)
    m.layer = f.layer
    m.mode = f.mode
    m.magnitude = float(f.magnitude)
    m.param_keys = list(f.params.keys())
    m.param_values = [float(v) for v in f.params.values()]
    m.profile = f.profile
    m.profile_time_s = float(f.profile_time_s)
    m.onset_s = float(f.onset_s)
    m.duration_s = float(f.duration_s)
    m.intermittency = f.intermittency
    m.period_s = float(f.period_s)
    m.duty = float(f.duty)
    m.rate_hz = float(f.rate_hz)
    m.seed = int(f.seed)
    return m


def fault_from_msg(m: FaultCaseMsg) -> FaultCase:
    """hil_msgs/FaultCase -> FaultCase; FaultError if the param arrays do not pair up.

    Empty profile/intermittency become step/none (the message's documented defaults).
    """
    keys, values = list(m.param_keys), list(m.param_values)
    if len(keys) != len(values):
        raise FaultError(f"field 'param_values': {len(values)} values for {len(keys)} param_keys; "
                         "they must pair up", field="param_values")
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise FaultError(f"field 'param_keys': duplicate keys {', '.join(dup)}", field="param_keys")
    return FaultCase(
        fault_id=m.fault_id, target=m.target, quantity=m.quantity, axes_mask=int(m.axes_mask),
        layer=m.layer or "measurement", mode=m.mode, magnitude=float(m.magnitude),
        params=Params(zip(keys, (float(v) for v in values), strict=True)),
        profile=m.profile or "step", profile_time_s=float(m.profile_time_s), onset_s=float(m.onset_s),
        duration_s=float(m.duration_s), intermittency=m.intermittency or "none", period_s=float(m.period_s),
        duty=float(m.duty), rate_hz=float(m.rate_hz), seed=int(m.seed))


def fault_set_msg(faults: Iterable[FaultCase | FaultCaseMsg], revision: int, t_ns: int,
                  frame_id: str = "") -> FaultSet:
    """hil_msgs/FaultSet of all faults, stamped with sim time t_ns; ``revision`` wraps to uint32.
    A fault given as a message (fault_injector's converted-once cache) is taken as it is."""
    m = FaultSet()
    m.header.stamp = stamp_from_ns(t_ns)
    m.header.frame_id = frame_id
    m.revision = int(revision) & 0xFFFFFFFF
    m.faults = [f if isinstance(f, FaultCaseMsg) else fault_to_msg(f) for f in faults]
    return m


def faults_from_set(m: FaultSet, dropped: list[tuple[str, str]] | None = None) -> tuple[FaultCase, ...]:
    """The FaultCases of a FaultSet (what a sensor node applies).

    A fault that slipped past validation with a field no consumer can convert (``range_problem``:
    a time beyond MAX_TIME_S, a fault id over 255 bytes, ...) is left out, so one bad fault never
    stops a node; ``dropped`` (when given) receives ``(fault_id, reason)`` of each one left out.
    """
    out: list[FaultCase] = []
    for msg in m.faults:
        try:
            f = fault_from_msg(msg)
            problem = f.range_problem()
        except FaultError as exc:
            problem, f = str(exc), None  # type: ignore[assignment]
        if problem is None and f is not None:
            out.append(f)
        elif dropped is not None:
            dropped.append((str(msg.fault_id)[:255], problem or "unreadable"))
    return tuple(out)


def event_code(name: str) -> int:
    if name not in EVENTS:
        raise FaultError(f"field 'event': unknown event {name!r}; allowed: {', '.join(EVENTS)}", field="event")
    return EVENTS[name]


def event_name(code: int) -> str:
    return _EVENT_NAMES.get(int(code), f"unknown({code})")


def event_msg(event: str, t_ns: int, fault: FaultCase | FaultCaseMsg | None = None, detail: str = "",
              fault_id: str | None = None) -> FaultEvent:
    """hil_msgs/FaultEvent at sim time t_ns (header.stamp and t_ns); fault as dataclass or message."""
    m = FaultEvent()
    m.header.stamp = stamp_from_ns(t_ns)
    m.t_ns = max(int(t_ns), 0)
    m.event = event_code(event)
    m.fault_id = fault_id if fault_id is not None else (fault.fault_id if fault is not None else "")
    m.detail = detail
    if isinstance(fault, FaultCaseMsg):
        m.fault = fault
    elif fault is not None:
        m.fault = fault_to_msg(fault)
    return m
