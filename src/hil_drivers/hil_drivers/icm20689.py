"""PX4's ICM-20689 SPI driver loop (PX4-Autopilot ``src/drivers/imu/invensense/icm20689``).

At every call and at least every ``period_ns`` (1250 us) since the last read: FIFO count
(``F2 00 00``), burst ``F4`` + 12 n bytes; count >= 512 or more than 32 records -> FIFO reset
(overflow); no record -> ``fifo_empty``; gyro from every record, accel from every second record
after the duplicate-pattern check (a broken pattern counts a ``bad_transfer``, the batch is still
used, as PX4 does); one configured register read back every 100 ms, a mismatch resets the chip (PX4
re-configures; no data for ``reset_downtime_ns``). Axes: the chip's +x fwd, +y left, +z up become
FRD (PX4 negates y and z), then the board rotation. Pure: bus, chip select and time are arguments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hil_drivers.loop import DriverLoop
from hil_drivers.ports import SpiPort
from hil_drivers.rotation import rotation_matrix

__all__ = ["ACCEL_MPS2_PER_LSB", "FIFO_MAX_SAMPLES", "FIFO_RECORD", "FIFO_SIZE", "GYRO_RADPS_PER_LSB",
           "ICM_CONFIG", "ImuReading", "Px4Icm20689Driver"]

G_MPS2 = 9.80665
ACCEL_MPS2_PER_LSB = G_MPS2 / 2048.0  # PX4: CONSTANTS_ONE_G / 2048 at +-16 g
GYRO_RADPS_PER_LSB = math.radians(2000.0 / 32768.0)  # PX4: radians(2000 / 32768) at +-2000 dps
FIFO_SIZE = 512
FIFO_RECORD = 12  # FIFO_EN 0x78: accel xyz, gyro xyz, int16 big-endian
FIFO_MAX_SAMPLES = 32  # PX4: min(512 / 12, sensor_gyro_fifo.x length)
_FLIP_YZ = np.array([1, -1, -1])  # chip +x fwd +y left +z up -> FRD (PX4 negates y and z)

# PX4's ICM-20689 register configuration (register, value), checked one per 100 ms.
ICM_CONFIG = ((0x6B, 0x01), (0x1A, 0x47), (0x1B, 0x18), (0x1C, 0x18), (0x1D, 0x08), (0x23, 0x78),
              (0x37, 0x80), (0x38, 0x01), (0x6A, 0x50))


@dataclass
class ImuReading:
    """Decoded FIFO content of one or more driver cycles, body FRD."""

    gyro_frd_radps: NDArray[np.float64]  # (N, 3)
    accel_frd_mps2: NDArray[np.float64]  # (M, 3)

    def mean(self) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
        n_g, n_a = len(self.gyro_frd_radps), len(self.accel_frd_mps2)  # np.mean's own sum and division
        g = np.add.reduce(self.gyro_frd_radps, axis=0) / n_g if n_g else None
        a = np.add.reduce(self.accel_frd_mps2, axis=0) / n_a if n_a else None
        return g, a


def _stack(parts: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    if len(parts) == 1:
        return parts[0]
    return np.vstack(parts) if parts else np.zeros((0, 3))


class Px4Icm20689Driver(DriverLoop):
    """PX4's ICM-20689 SPI driver loop over an SPI port (see the module docstring)."""

    def __init__(self, bus: SpiPort, cs: int, t0_ns: int, *, rotation: int = 0, period_ns: int = 1_250_000,
                 check_period_ns: int = 100_000_000, reset_downtime_ns: int = 100_000_000) -> None:
        super().__init__(period_ns, t0_ns)
        self.bus, self.cs = bus, cs
        self._rot = rotation_matrix(rotation)
        self.check_period_ns, self.reset_downtime_ns = check_period_ns, reset_downtime_ns
        self._checked = 0
        self._next_check_ns = t0_ns + check_period_ns
        self._t_last = int(t0_ns)
        self.configure(int(t0_ns))

    def _xfer(self, mosi: bytes, t_ns: int) -> bytes:
        return self.bus.transfer(self.cs, mosi, t_ns)

    def configure(self, t_ns: int) -> bool:
        """Reset, check WHO_AM_I, write the configuration, reset the FIFO (PX4's start sequence)."""
        self._xfer(b"\x6b\x80", t_ns)
        ok = self._xfer(b"\xf5\x00", t_ns)[1] == 0x98
        for reg, val in ICM_CONFIG:
            self._xfer(bytes((reg, val)), t_ns)
        self._xfer(bytes((0x6A, 0x50 | 0x04)), t_ns)  # USER_CTRL: FIFO_RST (self-clearing)
        if not ok:
            self.counters.bad_register += 1
        return ok

    @property
    def down(self) -> bool:
        """True while the driver waits out a chip reset (no data)."""
        return self._t_last < self._down_until_ns

    def run_until(self, t_ns: int) -> ImuReading:
        """Read the FIFO at ``t_ns`` (PX4's data-ready scheduling reads when samples are there), and
        before that every ``period_ns`` since the last read, so no read finds more than 32 records."""
        gyro: list[NDArray[np.float64]] = []
        accel: list[NDArray[np.float64]] = []
        t_ns = int(t_ns)
        times = []
        t = self._t_last + self.period_ns
        while t < t_ns:
            times.append(t)
            t += self.period_ns
        if t_ns > self._t_last:
            times.append(t_ns)
        for t in times:
            self._t_last = t
            self.counters.cycles += 1
            if t < self._down_until_ns:
                continue
            if t >= self._next_check_ns:
                self._next_check_ns = t + self.check_period_ns
                reg, val = ICM_CONFIG[self._checked]
                if self._xfer(bytes((reg | 0x80, 0)), t)[1] != val:
                    self.counters.bad_register += 1
                    self.counters.resets += 1
                    self.configure(t)
                    self._down_until_ns = t + self.reset_downtime_ns
                    continue
                self._checked = (self._checked + 1) % len(ICM_CONFIG)
            g, a = self._cycle(t)
            gyro += g
            accel += a
        return ImuReading(_stack(gyro), _stack(accel))

    def _fifo_reset(self, t: int) -> None:
        self._xfer(b"\x23\x00", t)
        self._xfer(bytes((0x6A, 0x50 | 0x04)), t)
        self._xfer(b"\x23\x78", t)

    def _cycle(self, t: int) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
        head = self._xfer(b"\xf2\x00\x00", t)
        count = (head[1] << 8) | head[2]
        if count >= FIFO_SIZE:
            self.counters.fifo_overflow += 1
            self._fifo_reset(t)
            return [], []
        samples = count // FIFO_RECORD
        if samples == 0:
            self.counters.fifo_empty += 1
            return [], []
        if samples > FIFO_MAX_SAMPLES:
            self.counters.fifo_overflow += 1
            self._fifo_reset(t)
            return [], []
        burst = self._xfer(b"\xf4" + bytes(FIFO_RECORD * samples), t)[1:]
        raw = np.frombuffer(burst, dtype=">i2").reshape(samples, 6).astype(np.float64)
        gyro = (raw[:, 3:6] * _FLIP_YZ) @ self._rot.T * GYRO_RADPS_PER_LSB
        first = 1
        if samples >= 4:  # the accel bytes (first 6 of a record) of records 0..3
            a0, a1, a2, a3 = (burst[k * FIFO_RECORD:k * FIFO_RECORD + 6] for k in range(4))
            if a0 == a1 and a2 == a3:
                first = 1
            elif a1 == a2:
                first = 0
            else:
                self.counters.bad_transfer += 1  # PX4 still publishes, then reports the failure
        accel = (raw[first::2, 0:3] * _FLIP_YZ) @ self._rot.T * ACCEL_MPS2_PER_LSB
        return [gyro], [accel]
