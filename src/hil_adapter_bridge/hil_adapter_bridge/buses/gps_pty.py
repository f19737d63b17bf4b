"""The GPS UART as a pseudo-terminal, so gpsd or any serial driver can open it.

``os.openpty()`` gives a master/slave pair; the driver opens :attr:`GpsPty.path` (the slave) and
sets its speed with termios as on a real port. :meth:`GpsPty.service` moves bytes at one sim
time: what the driver wrote goes through the :class:`UartLink` (decoded at the chip's baud), and
the chip's output decoded at the *slave's current termios speed* is written back, so a driver at
the wrong baud reads garbage exactly as on hardware. :meth:`serve` runs ``service`` in a loop on a
clock the caller passes (the node's sim clock, or a monotonic clock in a test).
"""

from __future__ import annotations

import os
import termios
import threading
import tty
from collections.abc import Callable

from ..errors import BridgeError
from .uart import UartLink

__all__ = ['GpsPty', 'termios_baud']

_SPEEDS = {getattr(termios, f'B{b}'): b for b in
           (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)
           if hasattr(termios, f'B{b}')}


def termios_baud(fd: int) -> int:
    """Output speed of the terminal ``fd`` in bit/s (0 when not a standard rate)."""
    return _SPEEDS.get(termios.tcgetattr(fd)[5], 0)


class GpsPty:
    """Pseudo-terminal in front of a :class:`UartLink` (POSIX only)."""

    def __init__(self, link: UartLink) -> None:
        self.link = link
        self.master_fd, self.slave_fd = os.openpty()
        tty.setraw(self.slave_fd)
        attrs = termios.tcgetattr(self.slave_fd)
        speed = getattr(termios, f'B{link.chip.baud}', termios.B9600)
        attrs[4] = attrs[5] = speed
        termios.tcsetattr(self.slave_fd, termios.TCSANOW, attrs)
        os.set_blocking(self.master_fd, False)
        self.path = os.ttyname(self.slave_fd)
        self.dropped_bytes = 0
        self._closed = False

    def service(self, t_ns: int) -> None:
        """One exchange at sim time ``t_ns``."""
        if self._closed:
            raise BridgeError('pty: closed')
        baud = termios_baud(self.slave_fd)
        if baud:
            self.link.host_baud = baud
        data = bytearray()
        while True:
            try:
                chunk = os.read(self.master_fd, 4096)
            except (BlockingIOError, OSError):
                break
            if not chunk:
                break
            data += chunk
        if data:
            self.link.host_write(bytes(data), t_ns)
        out = self.link.host_read(t_ns)
        if out:
            try:
                n = os.write(self.master_fd, out)
                self.dropped_bytes += len(out) - n
            except BlockingIOError:
                self.dropped_bytes += len(out)

    def serve(self, clock_ns: Callable[[], int], stop: threading.Event, period_s: float = 0.005) -> None:
        """Call :meth:`service` every ``period_s`` with ``clock_ns()`` until ``stop`` is set."""
        while not stop.wait(period_s):
            self.service(clock_ns())

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            os.close(self.master_fd)
            os.close(self.slave_fd)
