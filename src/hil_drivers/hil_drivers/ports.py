"""The transaction protocol the drivers talk: what a bus master on the flight controller can do.

A driver holds a port and a device selector (chip select, I2C address) and never sees the chip, the
wire or its faults; anything with these methods is a bus: hil_adapter_bridge's in-process
``SpiBus`` / ``I2cBus`` / ``UartLink`` (chip emulators + fault injector), its ``RemoteSpiBus`` /
``RemoteI2cBus`` (a soft FPGA's virtual bus socket), or a test double. Time is an argument
(``t_ns``, sim time): the drivers read no clock.
"""

from __future__ import annotations

from typing import Protocol

__all__ = ["I2cPort", "I2cReply", "SpiPort", "UartPort"]


class SpiPort(Protocol):
    """One SPI master: a chip-select frame, MOSI out, MISO back (same length)."""

    def transfer(self, cs: int, mosi: bytes, t_ns: int) -> bytes: ...


class I2cReply(Protocol):
    """What the I2C master saw: ``ack`` False when the address or a byte was NACKed; ``data`` read."""

    @property
    def ack(self) -> bool: ...

    @property
    def data(self) -> bytes: ...


class I2cPort(Protocol):
    """One I2C master: write, and write (register pointer) + repeated start + read."""

    def write(self, address: int, data: bytes, t_ns: int) -> I2cReply: ...

    def write_read(self, address: int, data: bytes, n: int, t_ns: int) -> I2cReply: ...


class UartPort(Protocol):
    """The host side of a serial port: the bytes its UART decoded up to ``t_ns``."""

    def host_read(self, t_ns: int) -> bytes: ...
