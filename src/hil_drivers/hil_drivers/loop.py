"""What every driver loop shares: PX4-style perf counters and the absolute sim-time grid."""

from __future__ import annotations

from dataclasses import dataclass

from hil_drivers.errors import DriverError

__all__ = ["DriverCounters", "DriverLoop"]


@dataclass
class DriverCounters:
    """PX4-style perf counters of one driver."""

    cycles: int = 0
    bad_transfer: int = 0
    bad_register: int = 0
    resets: int = 0
    fifo_empty: int = 0
    fifo_overflow: int = 0
    no_data: int = 0  # mag: DRDY not set; baro: ADC word 0; gnss: no NAV-PVT in the bytes
    crc_errors: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class DriverLoop:
    """A driver loop on the absolute grid ``k * period_ns`` (the first cycle after ``t0_ns``)."""

    def __init__(self, period_ns: int, t0_ns: int) -> None:
        if period_ns <= 0:
            raise DriverError(f"period_ns: {period_ns} not allowed (allowed: > 0 ns)")
        self.period_ns = int(period_ns)
        self.next_ns = (int(t0_ns) // self.period_ns + 1) * self.period_ns
        self.counters = DriverCounters()
        self._down_until_ns = -1

    def _due(self, t_ns: int) -> list[int]:
        out = []
        while self.next_ns <= t_ns:
            out.append(self.next_ns)
            self.next_ns += self.period_ns
        return out
