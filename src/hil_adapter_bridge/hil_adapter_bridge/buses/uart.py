"""UART (8N1) between a chip and a host, with the receiver sampling at its own baud.

:func:`uart_resample` builds the 8N1 waveform of a byte burst sent at ``tx_baud`` (idle 1, start 0,
8 data bits LSB first, stop 1; bytes back to back) and decodes it as a receiver clocked at
``rx_baud`` does: wait for a falling edge, sample the middle of the start bit (a false start is
skipped) and of each following bit, then look for the next edge after the middle of the stop bit.
Equal bauds pass the bytes through untouched; a few percent apart still decode (the usual UART
tolerance); a wrong baud gives the garbled bytes a real receiver would see. The waveform is a numpy
array; the receiver loop runs once per received character, not per bit.

:class:`UartLink` joins a :class:`~hil_adapter_bridge.chips.ublox_m8n.UbloxM8n`-like chip (``receive``,
``transmit`` -> chunks with their baud, ``baud``) to a host at ``host_baud``; faults act on TX as it
leaves the chip (line ``tx``) and, for a fault that names line ``rx``, on the chip's RX input.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import BridgeError
from .faults import DIR_FROM_CHIP, DIR_TO_CHIP, BusFaultInjector

__all__ = ['uart_resample', 'UartLink', 'frame_8n1']


def frame_8n1(data: bytes) -> np.ndarray:
    """(10 n,) line levels of ``data`` framed 8N1 (start 0, LSB first, stop 1)."""
    b = np.frombuffer(bytes(data), dtype=np.uint8)
    bits = np.unpackbits(b[:, None], axis=1, bitorder='little')
    n = len(b)
    frames = np.empty((n, 10), dtype=np.uint8)
    frames[:, 0] = 0
    frames[:, 1:9] = bits
    frames[:, 9] = 1
    return frames.reshape(-1)


def uart_resample(data: bytes, tx_baud: float, rx_baud: float) -> bytes:
    """Bytes a receiver at ``rx_baud`` decodes from ``data`` sent back to back at ``tx_baud``."""
    if tx_baud <= 0 or rx_baud <= 0:
        raise BridgeError('baud: must be > 0')
    if tx_baud == rx_baud or not data:
        return bytes(data)
    level = frame_8n1(data)
    n_bits = len(level)
    prev = np.concatenate([[1], level[:-1]])
    edges = np.flatnonzero((level == 0) & (prev == 1)).astype(np.float64)
    r = tx_baud / rx_baud                          # receiver bit time in sender bit times
    offsets = (np.arange(10) + 0.5) * r
    out = bytearray()
    t_ready = 0.0
    i = 0
    while True:
        i = int(np.searchsorted(edges, t_ready, side='left'))
        if i >= len(edges):
            break
        e = edges[i]
        idx = np.floor(e + offsets).astype(np.int64)
        samples = np.where(idx < n_bits, level[np.minimum(idx, n_bits - 1)], 1)
        if samples[0] != 0:                        # glitch, not a start bit
            t_ready = e + 0.5 * r + 1e-9
            continue
        out.append(int(np.packbits(samples[1:9], bitorder='little')[0]))
        t_ready = e + 9.5 * r
    return bytes(out)


class UartLink:
    """A chip's UART1 and the host's serial port (the host baud is what the driver configured)."""

    def __init__(self, chip: Any, host_baud: int = 9600, injector: BusFaultInjector | None = None,
                 name: str = 'ubx_m8n', instance: int = 0, target: str | None = None) -> None:
        self.chip = chip
        self.host_baud = int(host_baud)
        self.injector = injector or BusFaultInjector()
        self.name, self.instance, self.target = name, instance, target

    def host_write(self, data: bytes, t_ns: int) -> None:
        """The host sends ``data`` at ``host_baud`` starting at ``t_ns``."""
        if not data:
            return
        inj = self.injector
        wire = inj.apply(bytes(data), t_ns, 'rx', chip=self.name, instance=self.instance, bus='uart',
                         direction=DIR_TO_CHIP, target=self.target) \
            if inj.faults and inj.relevant('rx', self.target) else bytes(data)
        self.chip.receive(uart_resample(wire, self.host_baud, self.chip.baud), t_ns)

    def host_read(self, t_ns: int) -> bytes:
        """What the host's UART decoded of the chip's output finished by ``t_ns``."""
        out = bytearray()
        for c in self.chip.transmit(t_ns):
            wire = self.injector.apply(c.data, c.t_ns, 'tx', chip=self.name, instance=self.instance, bus='uart',
                                       direction=DIR_FROM_CHIP, target=self.target)
            out += uart_resample(wire, c.baud, self.host_baud)
        return bytes(out)
