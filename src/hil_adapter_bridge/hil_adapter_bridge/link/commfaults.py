"""Communication faults of the bridge: the current list, one bus fault injector, FAULT_MASKS records.

The bit work is the faults developer's ``hil_faults.models.communication.apply_bus_faults`` (FPGA
paper eq. 23-25, 27), called through part 1's ``buses.BusFaultInjector``, which also logs every
transfer a fault acted on as a ``RawFrameRecord`` (the fields of hil_msgs/RawFrame). This module
keeps the communication-layer faults of the latest FaultSet, feeds them to that injector (shared by
all buses the bridge drives itself: the MAVLink path's emulated buses, the NAV-PVT bytes, the UDP
datagrams), groups them by target for the FAULT_MASKS frames the FPGA gets, and converts between
``hil_faults.models.fault.FaultCase`` and the link's ``LinkFault``. A target without a fault costs
one dict lookup. Pure: no clock.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from hil_adapter_bridge.buses.faults import DIR_FROM_CHIP, BusFaultInjector, RawFrameRecord
from hil_adapter_bridge.link.protocol import Chip, LinkFault
from hil_faults.models.fault import FaultCase

__all__ = ["CHIP_OF_KIND", "LINK_CHIP_OF_KIND", "CommFaults", "case_from_link_fault", "link_fault_from_case",
           "split_target"]

# Sensor kind (the target name without its number) -> chip name of hil_msgs/RawFrame / link chip id.
CHIP_OF_KIND = {"imu": "icm20689", "mag": "ist8310", "baro": "ms5611", "gnss": "ubx_m8n"}
LINK_CHIP_OF_KIND = {"imu": Chip.ICM20689, "mag": Chip.IST8310, "baro": Chip.MS5611, "gnss": Chip.UBX_M8N}

_CASE_FIELDS = ("fault_id", "target", "quantity", "axes_mask", "layer", "mode", "magnitude", "profile",
                "profile_time_s", "onset_s", "duration_s", "intermittency", "period_s", "duty", "rate_hz",
                "seed")


def split_target(target: str) -> tuple[str, int]:
    """``'imu0'`` -> ``('imu', 0)``; no digits -> instance 0."""
    kind = target.rstrip("0123456789")
    digits = target[len(kind):]
    return kind, int(digits) if digits else 0


class CommFaults:
    """The communication-layer faults of one FaultSet, one injector for the bridge's own buses."""

    def __init__(self, apply_fn: Callable[..., Any] | None = None,
                 on_record: Callable[[RawFrameRecord], None] | None = None, record_all: bool = False) -> None:
        self.injector = BusFaultInjector((), apply_fn=apply_fn, record_all=record_all, on_record=on_record)
        self._by_target: dict[str, tuple[FaultCase, ...]] = {}
        self.revision = 0

    def set_faults(self, faults: Iterable[FaultCase], revision: int | None = None) -> None:
        """Keep the communication-layer faults of ``faults`` (FaultCase objects)."""
        comm = tuple(f for f in faults if getattr(f, "layer", "") == "communication")
        by: dict[str, list[FaultCase]] = {}
        for f in comm:
            by.setdefault(f.target, []).append(f)
        self._by_target = {k: tuple(v) for k, v in by.items()}
        self.injector.set_faults(comm)
        self.revision = self.revision + 1 if revision is None else int(revision)

    def for_target(self, target: str) -> tuple[FaultCase, ...]:
        return self._by_target.get(target, ())

    @property
    def targets(self) -> tuple[str, ...]:
        return tuple(self._by_target)

    def apply(self, data: bytes, target: str, t_ns: int, line: str, *, bus: str, chip: str | None = None,
              direction: int = DIR_FROM_CHIP) -> bytes:
        """The bytes of one transfer after ``target``'s faults on ``line`` (logged when one acted)."""
        if target not in self._by_target or not data:
            return data
        kind, instance = split_target(target)
        return self.injector.apply(data, t_ns, line, chip=chip or CHIP_OF_KIND.get(kind, kind), instance=instance,
                                   bus=bus, direction=direction, target=target)

    def take_records(self) -> list[RawFrameRecord]:
        out = self.injector.records
        self.injector.records = []
        return out


def link_fault_from_case(case: FaultCase) -> LinkFault:
    """hil_faults FaultCase -> LinkFault for a FAULT_MASKS frame."""
    kw = {k: getattr(case, k) for k in _CASE_FIELDS}
    return LinkFault(params=dict(case.params), **kw)


def case_from_link_fault(lf: LinkFault) -> FaultCase:
    """LinkFault -> hil_faults FaultCase (empty profile/intermittency mean step/none)."""
    kw = {k: getattr(lf, k) for k in _CASE_FIELDS}
    kw["profile"] = kw["profile"] or "step"
    kw["intermittency"] = kw["intermittency"] or "none"
    return FaultCase(params=dict(lf.params), **kw)
