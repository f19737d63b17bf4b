"""SPI bus: chip-select framing, full duplex, clock mode; faults on MISO (and MOSI) per transfer.

One :meth:`SpiBus.transfer` is one chip-select frame: the chip sees the MOSI bytes and returns
the MISO bytes clocked out in the same frame. A bus mode whose sampling edge differs from the
chip's (modes 1/2 against a mode 0/3 chip) delays every bit by one edge in both directions: the
whole transfer is shifted by one bit with numpy (the first bit reads 0). Faults: the injector is
applied to MISO as it leaves the chip (line ``miso``), and to MOSI as it reaches the chip only for
a fault that names line ``mosi``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import BridgeError
from .faults import DIR_FROM_CHIP, DIR_TO_CHIP, BusFaultInjector

__all__ = ['SpiBus', 'shift_one_bit']


def shift_one_bit(data: bytes) -> bytes:
    """The bit stream (MSB first) delayed by one bit: a 0 enters, the last bit is lost."""
    if not data:
        return data
    bits = np.unpackbits(np.frombuffer(data, dtype=np.uint8))
    bits = np.concatenate([[0], bits[:-1]]).astype(np.uint8)
    return np.packbits(bits).tobytes()


@dataclass
class _Slave:
    chip: Any
    name: str
    instance: int
    target: str | None
    max_clock_hz: float
    modes: tuple[int, ...]


class SpiBus:
    """An SPI bus with chips on chip-select lines.

    Parameters
    ----------
    mode: SPI mode 0..3 (CPOL, CPHA). clock_hz: SCLK [Hz] (sets the transfer duration).
    injector: communication faults + raw-frame log (none = clean bus).

    A frame requested at ``t_ns`` starts at ``max(t_ns, free_ns)`` and occupies the bus for
    ``8 n / clock_hz``; the chip sees the start time.
    """

    def __init__(self, mode: int = 3, clock_hz: float = 8e6, injector: BusFaultInjector | None = None) -> None:
        if mode not in (0, 1, 2, 3):
            raise BridgeError(f'mode: SPI mode {mode} invalid; allowed 0, 1, 2, 3')
        if not clock_hz > 0:
            raise BridgeError('clock_hz: must be > 0 Hz')
        self.mode = mode
        self.clock_hz = float(clock_hz)
        self.injector = injector or BusFaultInjector()
        self._slaves: dict[int, _Slave] = {}
        self.overclocked_transfers = 0
        self.free_ns = 0                         # end of the last CS frame

    def attach(self, cs: int, chip: Any, name: str = '', instance: int = 0, target: str | None = None) -> None:
        """Put ``chip`` (with ``spi_transfer(mosi, t_ns)``) on chip select ``cs``."""
        if not hasattr(chip, 'spi_transfer'):
            raise BridgeError(f'chip: {type(chip).__name__} has no spi_transfer(mosi, t_ns)')
        self._slaves[int(cs)] = _Slave(chip, name or type(chip).__name__.lower(), instance, target,
                                       float(getattr(chip, 'max_spi_clock_hz', float('inf'))),
                                       tuple(getattr(chip, 'supported_spi_modes', (0, 1, 2, 3))))

    @property
    def chip_selects(self) -> list[int]:
        return sorted(self._slaves)

    def transfer_time_ns(self, n_bytes: int) -> int:
        return int(round(8 * n_bytes * 1e9 / self.clock_hz))

    def transfer(self, cs: int, mosi: bytes, t_ns: int) -> bytes:
        """One CS frame at ``t_ns``; returns MISO as the master samples it (no chip: 0xFF)."""
        mosi = bytes(mosi)
        t_ns = int(t_ns)
        if t_ns < self.free_ns:                  # a frame starts when the previous one ended
            t_ns = self.free_ns
        self.free_ns = t_ns + int(8e9 * len(mosi) / self.clock_hz + 0.5)
        s = self._slaves.get(cs)
        if s is None:
            return b'\xff' * len(mosi)
        if self.clock_hz > s.max_clock_hz:
            self.overclocked_transfers += 1
        mismatch = self.mode not in s.modes
        inj = self.injector
        if not (inj.faults or inj.record_all) and not mismatch:   # clean bus: nothing to do on the wire
            inj.sequence += 1                    # as apply() would count it
            return s.chip.spi_transfer(mosi, t_ns)
        seen = inj.apply(mosi, t_ns, 'mosi', chip=s.name, instance=s.instance, bus='spi',
                         direction=DIR_TO_CHIP, target=s.target) if inj.faults and inj.relevant('mosi', s.target) \
            else mosi
        if mismatch:
            seen = shift_one_bit(seen)
        miso = s.chip.spi_transfer(seen, t_ns)
        if mismatch:
            miso = shift_one_bit(miso)
        return inj.apply(miso, t_ns, 'miso', chip=s.name, instance=s.instance, bus='spi',
                         direction=DIR_FROM_CHIP, target=s.target)
