"""PX4's IST8310 I2C driver loop (PX4-Autopilot ``src/drivers/magnetometer/isentek/ist8310``).

Every 20 ms: read STAT1..DATAZH (7 bytes from 0x02); only a set DRDY counts (else ``no_data``); then
CNTL1 = single measurement; a NACK counts a ``bad_transfer``; one configured register read back
every 100 ms, a mismatch resets the chip (soft reset + configuration, no data for
``reset_downtime_ns``). 16-bit mode scale 1320 LSB/gauss; the chip's +z up becomes FRD (PX4 negates
z), then the board rotation. Pure: bus, address and time are arguments.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hil_drivers.loop import DriverLoop
from hil_drivers.ports import I2cPort
from hil_drivers.rotation import rotation_matrix

__all__ = ["IST_CONFIG", "MAG_GAUSS_PER_LSB", "Px4Ist8310Driver"]

MAG_GAUSS_PER_LSB = 1.0 / 1320.0  # PX4 IST8310 16-bit mode
_FLIP_Z = np.array([1, 1, -1])  # IST8310 +z up -> FRD
IST_CONFIG = ((0x41, 0x24), (0x42, 0xC0), (0x0D, 0x70))


class Px4Ist8310Driver(DriverLoop):
    """PX4's IST8310 I2C driver loop over an I2C port (see the module doc)."""

    def __init__(self, bus: I2cPort, address: int, t0_ns: int, *, rotation: int = 0, period_ns: int = 20_000_000,
                 check_period_ns: int = 100_000_000, reset_downtime_ns: int = 50_000_000) -> None:
        super().__init__(period_ns, t0_ns)
        self.bus, self.address = bus, address
        self._rot = rotation_matrix(rotation)
        self.check_period_ns, self.reset_downtime_ns = check_period_ns, reset_downtime_ns
        self._checked = 0
        self._next_check_ns = t0_ns + check_period_ns
        self.configure(int(t0_ns))

    def _read(self, reg: int, n: int, t: int) -> bytes | None:
        r = self.bus.write_read(self.address, bytes((reg,)), n, t)
        if not r.ack:
            self.counters.bad_transfer += 1
            return None
        return r.data

    def _write(self, data: bytes, t: int) -> bool:
        ok = self.bus.write(self.address, data, t).ack
        if not ok:
            self.counters.bad_transfer += 1
        return ok

    def configure(self, t: int) -> bool:
        self._write(b"\x0b\x01", t)  # CNTL2 soft reset
        wai = self._read(0x00, 1, t)
        ok = wai is not None and wai[0] == 0x10
        for reg, val in IST_CONFIG:
            self._write(bytes((reg, val)), t)
        self._write(b"\x0a\x01", t)  # CNTL1: single measurement
        if not ok:
            self.counters.bad_register += 1
        return ok

    def run_until(self, t_ns: int) -> list[tuple[int, NDArray[np.float64]]]:
        """Decoded samples (cycle time, field (3,) [gauss] FRD) of the cycles up to ``t_ns``."""
        out = []
        for t in self._due(int(t_ns)):
            self.counters.cycles += 1
            if t < self._down_until_ns:
                continue
            if t >= self._next_check_ns:
                self._next_check_ns = t + self.check_period_ns
                reg, val = IST_CONFIG[self._checked]
                back = self._read(reg, 1, t)
                if back is None or back[0] != val:
                    self.counters.bad_register += 1
                    self.counters.resets += 1
                    self.configure(t)
                    self._down_until_ns = t + self.reset_downtime_ns
                    continue
                self._checked = (self._checked + 1) % len(IST_CONFIG)
            data = self._read(0x02, 7, t)
            if data is None:
                pass
            elif data[0] & 0x01:
                raw = np.frombuffer(data[1:7], dtype="<i2").astype(np.float64)
                out.append((t, (raw * _FLIP_Z) @ self._rot.T * MAG_GAUSS_PER_LSB))
            else:
                self.counters.no_data += 1
            self._write(b"\x0a\x01", t)
        return out
