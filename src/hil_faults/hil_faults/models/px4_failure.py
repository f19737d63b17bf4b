"""PX4's failure command as a front end: MAV_CMD_INJECT_FAILURE (420) onto the injector's fault cases.

PX4's ``failure <unit> <type> [-i N]`` console command and QGC/MAVSDK send COMMAND_LONG 420 with
param1 = FAILURE_UNIT, param2 = FAILURE_TYPE, param3 = instance (1-based, 0 = every instance). This
module is the one documented table that turns such a command into ``FaultCase`` objects (and the
``hil fault px4`` CLI and the bridge's MAVLink server both use it):

- ``plan(unit, type, instance, instances)`` -> a :class:`Plan`: the faults to schedule (onset now:
  ``onset_s = 0`` sent with ``relative_onset``, open-ended until ``ok``), or the ids this front end
  owns to clear (``ok``), or a refusal (``UNSUPPORTED`` for a unit/type without a mapping, ``DENIED``
  for an unknown instance or unusable parameters) with the reason;
- ``execute(plan, list_ids, inject, clear)`` runs a plan against an injector given as three calls
  (the bridge passes ROS service calls, the tests an in-memory ``FaultSchedule``), so the ACK is
  ACCEPTED only once the injector accepted every fault.

Faults this front end schedules have ids ``px4-<unit>-<target>-<type>[-<quantity>]-<n>``; ``ok``
clears exactly the ids of that unit and instance, and a new type replaces the old one (PX4 holds one
failure type per unit instance). Faults are at the chip layer (``communication``) where the unit has
its own bus (mag on I2C, baro on SPI, GNSS on its UART); gyro and accel share the ICM-20689's SPI
bus, so their faults are per-quantity ``measurement`` modes (an open MISO would take both). Pure:
no ROS, no pymavlink (the codes are PX4's ``FAILURE_UNIT``/``FAILURE_TYPE`` enums, checked against
pymavlink's constants by the tests).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from hil_faults.errors import FaultError
from hil_faults.models import catalog
from hil_faults.models.fault import FaultCase, shown
from hil_faults.models.schedule import FaultSchedule

__all__ = [
    "MAV_CMD_INJECT_FAILURE",
    "RESULT_ACCEPTED",
    "RESULT_DENIED",
    "RESULT_FAILED",
    "RESULT_UNSUPPORTED",
    "TYPES",
    "UNITS",
    "Row",
    "Outcome",
    "Plan",
    "execute",
    "mapping",
    "markdown_table",
    "owned_prefix",
    "plan",
    "schedule_calls",
    "type_code",
    "unit_code",
]

MAV_CMD_INJECT_FAILURE = 420
RESULT_ACCEPTED, RESULT_DENIED, RESULT_UNSUPPORTED, RESULT_FAILED = 0, 2, 3, 4  # MAV_RESULT

# PX4's FAILURE_UNIT (MAVLink common.xml), by the ``failure`` command's names.
UNITS: Mapping[str, int] = {
    "gyro": 0, "accel": 1, "mag": 2, "baro": 3, "gps": 4, "optical_flow": 5, "vio": 6,
    "distance_sensor": 7, "airspeed": 8, "battery": 100, "motor": 101, "servo": 102, "avoidance": 103,
    "rc_signal": 104, "mavlink_signal": 105,
}
# PX4's FAILURE_TYPE.
TYPES: Mapping[str, int] = {
    "ok": 0, "off": 1, "stuck": 2, "garbage": 3, "wrong": 4, "slow": 5, "delayed": 6, "intermittent": 7,
}
_UNIT_NAME = {v: k for k, v in UNITS.items()}
_TYPE_NAME = {v: k for k, v in TYPES.items()}

# unit -> (sensor kind of the campaign's instances, or "motor"; measurement quantities)
_UNIT_TARGET: Mapping[str, tuple[str, tuple[str, ...]]] = {
    "gyro": ("imu", ("gyro",)), "accel": ("imu", ("accel",)), "mag": ("mag", ("mag",)),
    "baro": ("baro", ("pressure",)), "gps": ("gnss", ("position", "velocity")), "motor": ("motor", ()),
}
_NO_SENSOR = "the campaign's sensor set has no {} (sensor kinds: imu, mag, baro, gnss)"
_UNSUPPORTED_UNITS: Mapping[str, str] = {
    "optical_flow": _NO_SENSOR.format("optical flow sensor"), "vio": _NO_SENSOR.format("VIO"),
    "distance_sensor": _NO_SENSOR.format("distance sensor"), "airspeed": _NO_SENSOR.format("airspeed sensor"),
    "battery": "no battery model in the vehicle simulation",
    "servo": "no servo model (the airframes are multirotors: actuator faults are rotor loss of effectiveness)",
    "avoidance": "no avoidance system in the platform", "rc_signal": "no RC link in the platform",
    "mavlink_signal": "the MAVLink link is the HIL link itself (not faulted by this front end)",
}

# Documented magnitudes of the measurement mappings (quantity unit; see the README table).
WRONG_JUMP = {"gyro": 0.1, "accel": 1.0, "mag": 1.0e-5, "pressure": 100.0, "position": 30.0}
SLOW_DIVISOR = 10.0  # slow: rate divided by 10
DELAY_S = 0.5  # delayed: 0.5 s
INTERMITTENT_PERIOD_S, INTERMITTENT_DUTY = 1.0, 0.5  # intermittent: off 0.5 s of every 1 s
BUS_BER = 1.0e-3  # garbage on a bus: bit-error rate
MOTOR_WRONG_LOE = 0.7  # motor wrong: 30 % loss of effectiveness


def _meas(mode: str, q: str, **kw: Any) -> dict[str, Any]:
    return {"layer": "measurement", "mode": mode, "quantity": q, **kw}


def _templates(unit: str, ftype: str) -> tuple[list[dict[str, Any]], str]:
    """(FaultCase fields without target and id, one dict per case; or [] and why unsupported)."""
    if unit in _UNSUPPORTED_UNITS:
        return [], _UNSUPPORTED_UNITS[unit]
    kind, qs = _UNIT_TARGET[unit]
    if kind == "motor":
        if ftype == "off":
            return [{"layer": "actuator", "mode": "loe", "magnitude": 0.0}], ""
        if ftype == "wrong":
            return [{"layer": "actuator", "mode": "loe", "magnitude": MOTOR_WRONG_LOE}], ""
        return [], f"motor {ftype}: the rotor model has only loss of effectiveness (motor off, wrong)"
    own_bus = kind in ("mag", "baro", "gnss")  # gyro and accel share the ICM-20689's bus
    if ftype == "off":
        if own_bus:
            return [{"layer": "communication", "mode": "open"}], ""
        return [_meas("off", q) for q in qs], ""
    if ftype == "garbage":
        if own_bus:
            return [{"layer": "communication", "mode": "noise", "magnitude": BUS_BER}], ""
        return [_meas("garbage", q) for q in qs], ""
    if ftype == "stuck":
        if kind == "gnss":
            return [{"layer": "receiver", "mode": "filter_freeze"}], ""
        return [_meas("stuck", q) for q in qs], ""
    if ftype == "wrong":
        q = qs[0]  # GNSS: a position jump, the velocity stays true
        return [_meas("wrong", q, magnitude=WRONG_JUMP[q], axes_mask=3 if kind == "gnss" else 0)], ""
    if ftype == "slow":
        return [_meas("slow", q, magnitude=SLOW_DIVISOR) for q in qs], ""
    if ftype == "delayed":
        return [_meas("delayed", q, magnitude=DELAY_S) for q in qs], ""
    if ftype == "intermittent":
        return [_meas("intermittent", q, intermittency="periodic", period_s=INTERMITTENT_PERIOD_S,
                      duty=INTERMITTENT_DUTY) for q in qs], ""
    raise AssertionError(ftype)


@dataclass(frozen=True)
class Row:
    """One row of the table: what (unit, type) becomes, per instance (target left empty)."""

    unit: str
    ftype: str
    cases: tuple[FaultCase, ...] = ()
    clear: bool = False  # type ok: clear this front end's faults of the unit instance
    unsupported: str = ""  # non-empty: no mapping, and why


def mapping(unit: str, ftype: str) -> Row:
    """The table row of a unit and a type given by name (see ``UNITS`` and ``TYPES``)."""
    unit_code(unit)
    type_code(ftype)
    if ftype == "ok":
        if unit in _UNSUPPORTED_UNITS:
            return Row(unit, ftype, unsupported=_UNSUPPORTED_UNITS[unit])
        return Row(unit, ftype, clear=True)
    tpl, why = _templates(unit, ftype)
    return Row(unit, ftype, tuple(FaultCase(**t) for t in tpl), unsupported=why)


def _code(value: str | int | float, table: Mapping[str, int], what: str) -> int:
    names = ", ".join(f"{k} ({v})" for k, v in table.items())
    if isinstance(value, str):
        if value in table:
            return table[value]
        raise FaultError(f"field '{what}': unknown {what} {shown(value, 40)}; allowed: {names}", field=what)
    if isinstance(value, bool) or not (isinstance(value, int | float) and math.isfinite(value)
                                       and value == int(value) and int(value) in table.values()):
        raise FaultError(f"field '{what}': unknown {what} code {shown(value, 40)}; allowed: {names}", field=what)
    return int(value)


def unit_code(value: str | int | float) -> int:
    """FAILURE_UNIT code of a name or a code; FaultError naming the allowed units otherwise."""
    return _code(value, UNITS, "unit")


def type_code(value: str | int | float) -> int:
    """FAILURE_TYPE code of a name or a code; FaultError naming the allowed types otherwise."""
    return _code(value, TYPES, "type")


def owned_prefix(unit: str, target: str) -> str:
    """Id prefix of this front end's faults on one unit instance (``px4-gyro-imu0-``)."""
    return f"px4-{unit}-{target}-"


@dataclass(frozen=True)
class Plan:
    """What one command asks of the injector (``result`` != ACCEPTED: refused, ``reason`` says why)."""

    result: int
    reason: str
    unit: str = ""
    ftype: str = ""
    targets: tuple[str, ...] = ()
    faults: tuple[FaultCase, ...] = ()  # ids without the serial: execute appends ``-<n>``
    clear: bool = False

    @property
    def prefixes(self) -> tuple[str, ...]:
        return tuple(owned_prefix(self.unit, t) for t in self.targets)


def plan(unit: Any, ftype: Any, instance: Any, instances: Mapping[str, Sequence[str]]) -> Plan:
    """The plan of one command. ``unit``/``ftype``: codes (MAVLink floats) or names; ``instance``:
    1-based, 0 = every instance; ``instances``: kind (imu, mag, baro, gnss, motor) -> the instance
    names in order (``imu0, imu1``); a kind without a list accepts ``<kind><instance - 1>``
    (motors: ``motor<i>``; instance 0 then means ``motors``)."""
    for fld, v in (("param1 FAILURE_UNIT", unit), ("param2 FAILURE_TYPE", ftype)):
        if isinstance(v, float) and not (math.isfinite(v) and v == int(v)):
            return Plan(RESULT_DENIED, f"{fld} {shown(v, 20)}: allowed: an integer code")
    try:
        u = _UNIT_NAME[unit_code(unit)]
        t = _TYPE_NAME[type_code(ftype)]
    except FaultError as exc:
        fld = "param1 FAILURE_UNIT" if exc.field == "unit" else "param2 FAILURE_TYPE"
        return Plan(RESULT_UNSUPPORTED, f"{fld}: {exc}")
    row = mapping(u, t)
    if row.unsupported:
        return Plan(RESULT_UNSUPPORTED, f"{u} {t}: {row.unsupported}")
    if isinstance(instance, bool) or not (isinstance(instance, int | float) and math.isfinite(instance)
                                          and instance == int(instance) and 0 <= instance <= 255):
        return Plan(RESULT_DENIED, f"param3 instance {shown(instance, 20)}: allowed: an integer 0..255 "
                                      "(1 = the first instance, 0 = all)")
    n = int(instance)
    kind = _UNIT_TARGET[u][0]
    known = instances.get(kind)
    targets: tuple[str, ...]
    if known is None:  # no list: name by number
        targets = ("motors",) if kind == "motor" and n == 0 else (f"{kind}{max(n - 1, 0)}",)
    elif n == 0:
        targets = tuple(known)
    elif n <= len(known):
        targets = (known[n - 1],)
    else:
        names = ", ".join(f"{i + 1} = {k}" for i, k in enumerate(known)) or "none configured"
        return Plan(RESULT_DENIED, f"param3 instance {n}: no {u} instance {n}; allowed: 0 = all, {names}")
    if not targets:
        return Plan(RESULT_DENIED, f"{u}: no {kind} instance found")
    faults = tuple(c.replace(target=tg, fault_id=owned_prefix(u, tg) + t + (
        f"-{c.quantity}" if len(row.cases) > 1 else "")) for tg in targets for c in row.cases)
    return Plan(RESULT_ACCEPTED, "", u, t, targets, faults, row.clear)


@dataclass
class Outcome:
    result: int
    reason: str
    fault_ids: list[str] = field(default_factory=list)  # scheduled (or, for ok, cleared)


def execute(p: Plan, list_ids: Callable[[], Sequence[str]], inject: Callable[[FaultCase], tuple[bool, str]],
            clear: Callable[[str], tuple[bool, str]]) -> Outcome:
    """Run a plan on an injector: ``list_ids()`` the scheduled ids, ``inject(fault)`` -> (accepted,
    fault id or reason) with the onset relative to now, ``clear(id)`` -> (accepted, reason).

    All or nothing: a refused fault clears the ones this plan already scheduled (DENIED with the
    injector's reason); once all are in, the unit instance's earlier faults are cleared (a new type
    replaces the old). ``ok`` clears them (ACCEPTED also when there were none)."""
    if p.result != RESULT_ACCEPTED:
        return Outcome(p.result, p.reason)
    existing = list(list_ids())
    old = [i for i in existing if i.startswith(p.prefixes)]
    if p.clear:
        for fid in old:
            ok, why = clear(fid)
            if not ok:
                return Outcome(RESULT_FAILED, f"clearing {fid}: {why}")
        return Outcome(RESULT_ACCEPTED, f"cleared {len(old)} fault(s)", old)
    taken = set(existing)
    done: list[str] = []
    for f in p.faults:
        k = 1
        while f"{f.fault_id}-{k}" in taken:
            k += 1
        fid = f"{f.fault_id}-{k}"
        taken.add(fid)
        ok, answer = inject(f.with_id(fid))
        if not ok:
            for d in done:
                clear(d)
            return Outcome(RESULT_DENIED, f"fault injector refused {fid}: {answer}")
        done.append(answer)
    for fid in old:
        clear(fid)
    return Outcome(RESULT_ACCEPTED, f"scheduled {', '.join(done)}", done)


def schedule_calls(schedule: FaultSchedule, now_s: Callable[[], float]) -> tuple[
        Callable[[], list[str]], Callable[[FaultCase], tuple[bool, str]], Callable[[str], tuple[bool, str]]]:
    """``execute``'s three calls on an in-process ``FaultSchedule`` (offline use, tests); ``now_s()``
    is the sim time a relative onset counts from."""

    def inject(f: FaultCase) -> tuple[bool, str]:
        try:
            return True, schedule.inject(f, now_s(), relative_onset=True).fault_id
        except FaultError as exc:
            return False, str(exc)

    def clear(fault_id: str) -> tuple[bool, str]:
        try:
            schedule.clear(fault_id)
            return True, ""
        except FaultError as exc:
            return False, str(exc)

    return (lambda: [f.fault_id for f in schedule.faults]), inject, clear


def _describe(c: FaultCase) -> str:
    spec = catalog.MODES[c.layer][c.mode]
    parts = [f"{c.layer} `{c.mode}`"]
    if c.quantity:
        parts.append(f"on {c.quantity}")
    if spec.magnitude_kind != "ignored":
        unit = catalog.magnitude_unit(c.layer, c.mode, c.quantity)
        parts.append(f"{c.magnitude:g}" + ("" if unit == "1" else f" {unit}"))
    if c.axes_mask:
        parts.append("axes " + "".join(a for i, a in enumerate("NED") if c.axes_mask >> i & 1))
    if c.intermittency == "periodic":
        parts.append(f"periodic {c.period_s:g} s duty {c.duty:g}")
    return " ".join(parts)


def markdown_table() -> str:
    """The README table: every unit and type (rows: units; cells: the fault cases or why not)."""
    lines = ["| unit (code) | " + " | ".join(f"{t} ({c})" for t, c in TYPES.items()) + " |",
             "| --- |" + " --- |" * len(TYPES)]
    for u, code in UNITS.items():
        if u in _UNSUPPORTED_UNITS:
            lines.append(f"| `{u}` ({code}) | UNSUPPORTED: {_UNSUPPORTED_UNITS[u]} |" + " |" * (len(TYPES) - 1))
            continue
        cells = []
        for t in TYPES:
            row = mapping(u, t)
            cells.append("clear" if row.clear else "UNSUPPORTED" if row.unsupported
                         else "; ".join(_describe(c) for c in row.cases))
        lines.append(f"| `{u}` ({code}) | " + " | ".join(cells) + " |")
    return "\n".join(lines)
