"""I2C bus: start/stop, 7-bit address + R/W, ACK/NACK, repeated start; faults on SDA.

The chip-driven part of SDA is what the fault function sees, as one frame per transaction phase:
for a read, the data bytes the chip sends followed by one *ACK slot* byte for the address; for a
write, one ACK slot for the address and one per data byte. An ACK slot is the chip's ACK drive
(0xFF = the chip pulls SDA low = ACK); the master sees an ACK when its bit 7 (the bit on the wire)
is still 1 after the faults: an open line (eq. 24, AND 0) loses the ACK, noise (eq. 23) loses it
at the bit error rate, a short (eq. 25, OR 1) forces it. The chip itself acts on what it received:
a write stops after the first byte whose ACK the master did not see; a read happens in the chip
even when the master then discards it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..errors import BridgeError
from .faults import DIR_FROM_CHIP, BusFaultInjector

__all__ = ['I2cBus', 'I2cResult']

ACK_SLOT = 0xFF


@dataclass(frozen=True)
class I2cResult:
    """Outcome seen by the master: ``ack`` False when the address or a byte was NACKed."""

    ack: bool
    data: bytes = b''
    acked_bytes: int = 0


@dataclass
class _Device:
    chip: Any
    name: str
    instance: int
    target: str | None


class I2cBus:
    """An I2C bus with chips at 7-bit addresses (``clock_hz`` sets the byte time: 9 clocks).

    A transaction requested at ``t_ns`` starts at ``max(t_ns, free_ns)``: the bus is occupied
    (address + data bytes, 9 clocks each) until ``free_ns``, and a repeated-start read follows the
    write phase at its end. The chips see these start times.
    """

    def __init__(self, clock_hz: float = 400e3, injector: BusFaultInjector | None = None) -> None:
        if not clock_hz > 0:
            raise BridgeError('clock_hz: must be > 0 Hz')
        self.clock_hz = float(clock_hz)
        self.injector = injector or BusFaultInjector()
        self._devices: dict[int, _Device] = {}
        self.free_ns = 0                         # end of the last transaction on the bus

    def _start(self, t_ns: int, n_bytes: int) -> int:
        """A transaction starts when the bus is free (no earlier than the previous one ended)."""
        t0 = max(int(t_ns), self.free_ns)
        self.free_ns = t0 + (1 + n_bytes) * self.byte_time_ns()
        return t0

    def attach(self, address: int, chip: Any, name: str = '', instance: int = 0, target: str | None = None) -> None:
        """Put ``chip`` (with ``i2c_write(data, t_ns)`` and ``i2c_read(n, t_ns)``) at ``address``."""
        if not 0x08 <= int(address) <= 0x77:
            raise BridgeError(f'address: 7-bit I2C address {address:#x} outside 0x08..0x77')
        if not (hasattr(chip, 'i2c_write') and hasattr(chip, 'i2c_read')):
            raise BridgeError(f'chip: {type(chip).__name__} lacks i2c_write/i2c_read')
        self._devices[int(address)] = _Device(chip, name or type(chip).__name__.lower(), instance, target)

    @property
    def addresses(self) -> list[int]:
        return sorted(self._devices)

    def byte_time_ns(self) -> int:
        return int(round(9e9 / self.clock_hz))

    def _faulted(self, frame: bytes, t_ns: int, d: _Device) -> bytes:
        return self.injector.apply(frame, t_ns, 'sda', chip=d.name, instance=d.instance, bus='i2c',
                                   direction=DIR_FROM_CHIP, target=d.target)

    def write(self, address: int, data: bytes, t_ns: int) -> I2cResult:
        """START, address+W, data bytes, STOP."""
        data = bytes(data)
        t_ns = self._start(t_ns, len(data))
        d = self._devices.get(int(address))
        if d is None:
            return I2cResult(False)
        inj = self.injector
        if inj.faults or inj.record_all:
            slots = self._faulted(bytes([ACK_SLOT]) * (1 + len(data)), t_ns, d)
            seen = [bool(b & 0x80) for b in slots]
            if not seen[0]:
                return I2cResult(False)
            n_ok = next((i for i, a in enumerate(seen[1:]) if not a), len(data))
            delivered = data[:n_ok + 1] if n_ok < len(data) else data
        else:                                          # clean bus: every slot ACKed
            inj.sequence += 1                          # as apply() would count it
            n_ok, delivered = len(data), data
        accepted = int(d.chip.i2c_write(delivered, t_ns))
        if delivered and accepted == 0:               # chip busy (e.g. MS5611 reset): address NACK
            return I2cResult(False)
        n_ok = min(n_ok, accepted)
        return I2cResult(n_ok == len(data), acked_bytes=n_ok)

    def read(self, address: int, n: int, t_ns: int) -> I2cResult:
        """START, address+R, ``n`` bytes (master ACKs all but the last), STOP."""
        t_ns = self._start(t_ns, int(n))
        d = self._devices.get(int(address))
        if d is None:
            return I2cResult(False, b'\xff' * n)
        data = d.chip.i2c_read(int(n), t_ns)
        inj = self.injector
        if not (inj.faults or inj.record_all):         # clean bus: the bytes as the chip sent them
            inj.sequence += 1
            return I2cResult(True, bytes(data), n)
        frame = self._faulted(bytes(data) + bytes([ACK_SLOT]), t_ns, d)
        if not frame[-1] & 0x80:
            return I2cResult(False, b'\xff' * n)
        return I2cResult(True, frame[:-1], n)

    def write_read(self, address: int, data: bytes, n: int, t_ns: int) -> I2cResult:
        """Write ``data`` (register pointer), repeated START, read ``n`` bytes."""
        w = self.write(address, data, t_ns)
        if not w.ack:
            return I2cResult(False, b'\xff' * n, w.acked_bytes)
        return self.read(address, n, self.free_ns)
