"""PX4's MS5611 SPI driver loop, and the datasheet arithmetic the chip emulator inverts (PROM CRC4 of
AN520, first + second order compensation with integer floor shifts, as PX4 computes it).

Loop (every 10 ms at OSR 1024): ADC read of the conversion started one cycle before, then the next
conversion in a D2, D1, D1, D1 cycle; a zero ADC word is an error (no sample); the PROM is read and
its CRC4 checked before the first conversion (a bad CRC or an all-zero PROM counts a CRC error,
resets the chip and is retried next cycle). Pure: bus, chip select and time come in as arguments.
"""

from __future__ import annotations

from collections.abc import Sequence

from hil_drivers.errors import DriverError
from hil_drivers.loop import DriverLoop
from hil_drivers.ports import SpiPort

__all__ = ["DEFAULT_COEFFS", "Px4Ms5611Driver", "compensate", "crc4"]

DEFAULT_COEFFS = (40127, 36924, 23317, 23282, 33464, 28312)


def crc4(prom: Sequence[int]) -> int:
    """CRC4 of the 8 PROM words (AN520): word 7's low byte (the CRC itself) is cleared first."""
    if len(prom) != 8:
        raise DriverError(f'prom: expected 8 words, got {len(prom)}')
    words = [int(w) & 0xFFFF for w in prom]
    words[7] &= 0xFF00
    rem = 0
    for cnt in range(16):
        w = words[cnt >> 1]
        rem ^= (w & 0xFF) if cnt & 1 else (w >> 8)
        for _ in range(8):
            rem = ((rem << 1) ^ 0x3000) if rem & 0x8000 else (rem << 1)
            rem &= 0xFFFF
    return (rem >> 12) & 0xF


def temp_off_sens(d2: int, c: Sequence[int]) -> tuple[int, int, int]:
    """TEMP [0.01 degC], OFF and SENS of D2 with the second-order terms below 20 degC (and -15 degC)."""
    c1, c2, c3, c4, c5, c6 = c
    dt = d2 - (c5 << 8)
    temp = 2000 + ((dt * c6) >> 23)
    off = (c2 << 16) + ((c4 * dt) >> 7)
    sens = (c1 << 15) + ((c3 * dt) >> 8)
    if temp < 2000:
        t2 = (dt * dt) >> 31
        aux = (temp - 2000) ** 2
        off2 = (5 * aux) >> 1
        sens2 = (5 * aux) >> 2
        if temp < -1500:
            aux2 = (temp + 1500) ** 2
            off2 += 7 * aux2
            sens2 += (11 * aux2) >> 1
        temp -= t2
        off -= off2
        sens -= sens2
    return temp, off, sens


def compensate(d1: int, d2: int, c: Sequence[int] = DEFAULT_COEFFS) -> tuple[int, int]:
    """Datasheet compensation, first and second order: (P [Pa], TEMP [0.01 degC]).

    Integer arithmetic with floor division by the powers of two (arithmetic shifts).
    """
    temp, off, sens = temp_off_sens(int(d2), tuple(int(v) for v in c))
    return (((int(d1) * sens) >> 21) - off) >> 15, temp


class Px4Ms5611Driver(DriverLoop):
    """PX4's MS5611 SPI driver loop (OSR 1024; see the module doc)."""

    CMD_D1, CMD_D2, CMD_RESET, CMD_ADC = 0x44, 0x54, 0x1E, 0x00

    def __init__(self, bus: SpiPort, cs: int, t0_ns: int, *, period_ns: int = 10_000_000) -> None:
        super().__init__(period_ns, t0_ns)
        self.bus, self.cs = bus, cs
        self.coeffs: tuple[int, ...] | None = None
        self._phase = -1  # conversion in progress: -1 none, 0 D2, 1..3 D1
        self._d2: int | None = None
        self._reset_at = int(t0_ns)
        self._xfer(bytes((self.CMD_RESET,)), int(t0_ns))

    def _xfer(self, mosi: bytes, t: int) -> bytes:
        return self.bus.transfer(self.cs, mosi, t)

    def _read_prom(self, t: int) -> bool:
        words = []
        for i in range(8):
            r = self._xfer(bytes((0xA0 + 2 * i, 0, 0)), t)
            words.append((r[1] << 8) | r[2])
        if crc4(words) != (words[7] & 0x0F) or all(w == 0 for w in words):
            self.counters.crc_errors += 1
            return False
        self.coeffs = tuple(words[1:7])
        return True

    def run_until(self, t_ns: int) -> list[tuple[int, float, float]]:
        """Decoded samples (cycle time, pressure [Pa], temperature [degC]) up to ``t_ns``."""
        out = []
        for t in self._due(int(t_ns)):
            self.counters.cycles += 1
            if self.coeffs is None:
                if not self._read_prom(t):
                    self._xfer(bytes((self.CMD_RESET,)), t)
                    continue
            if self._phase >= 0:
                r = self._xfer(b"\x00\x00\x00\x00", t)
                raw = (r[1] << 16) | (r[2] << 8) | r[3]
                if raw == 0:
                    self.counters.no_data += 1
                elif self._phase == 0:
                    self._d2 = raw
                elif self._d2 is not None and self.coeffs is not None:
                    p_pa, temp_cdegc = compensate(raw, self._d2, self.coeffs)
                    out.append((t, float(p_pa), temp_cdegc / 100.0))
            self._phase = (self._phase + 1) % 4
            self._xfer(bytes((self.CMD_D2 if self._phase == 0 else self.CMD_D1,)), t)
        return out
