"""TE MS5611-01BA barometer (SPI mode 0/3 or I2C 0x76/0x77): commands, PROM/CRC4, ADC, inverse.

Design: a pure command state machine with explicit time. RESET (0x1E) makes the chip busy for
2.8 ms and reloads the PROM; PROM reads (0xA0 + 2i) return the 16-bit words (C1..C6 configured,
word 7 carries the CRC4 of AN520); CONVERT D1/D2 (0x40..0x48 / 0x50..0x58) latches the physical
sample at the command time and finishes after the OSR's maximum conversion time; ADC read (0x00)
returns the 24-bit result once, and 0 when no conversion has finished (before it ends, or twice).

The raw values come from :func:`inverse_compensation`: the exact integer D1, D2 that the
datasheet's first + second order compensation (:func:`compensate`, integer math with floor
shifts as PX4 does) maps back to the true pressure [Pa] and temperature [0.01 degC]. ArduPilot
evaluates the same formulas in float; its result is within 1 Pa / 0.01 degC of these integers. :func:`compensate` and
:func:`crc4` are the driver's (``hil_drivers.ms5611``), re-exported here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from hil_drivers.ms5611 import DEFAULT_COEFFS, compensate, crc4, temp_off_sens

from ..errors import BridgeError
from ._common import ScalarSeries, is_scalar

__all__ = ['Ms5611', 'compensate', 'inverse_compensation', 'crc4', 'make_prom',
           'CONVERSION_TIME_NS', 'RESET_TIME_NS', 'DEFAULT_COEFFS']

CONVERSION_TIME_NS = {0: 600_000, 1: 1_170_000, 2: 2_280_000, 3: 4_540_000, 4: 9_040_000}  # OSR 256..4096
RESET_TIME_NS = 2_800_000
I2C_ADDRESSES = (0x76, 0x77)
D_MAX = (1 << 24) - 1
_D2_CACHE: dict[tuple[int, ...], int] = {}   # pure memo: TEMP target + coeffs -> D2


def make_prom(coeffs: Sequence[int] = DEFAULT_COEFFS, word0: int = 0xFFFF, serial: int = 0) -> list[int]:
    """8 PROM words with C1..C6 = ``coeffs``, factory word 0 and a 12-bit serial + valid CRC4."""
    if len(coeffs) != 6 or not all(0 <= int(c) <= 0xFFFF for c in coeffs):
        raise BridgeError('coeffs: expected six unsigned 16-bit calibration words C1..C6')
    if not 0 <= serial <= 0xFFF:
        raise BridgeError('serial: expected 0..4095 (12 bits in PROM word 7, bits 15:4)')
    prom = [int(word0) & 0xFFFF, *(int(c) for c in coeffs), (serial << 4) & 0xFFF0]
    prom[7] |= crc4(prom)
    return prom


def _temp_of_d2(d2: int, c: Sequence[int]) -> int:
    return compensate(0, d2, c)[1]


def _smallest_reaching(f, target: int, guess: int) -> int:
    """Smallest x in [0, D_MAX] with f(x) >= target for a non-decreasing f, from a close guess."""
    x = min(max(int(guess), 0), D_MAX)
    step = 1
    if f(x) >= target:                              # walk down until below, then bisect
        lo, hi = x, x
        while lo > 0 and f(lo) >= target:
            hi, lo = lo, max(lo - step, 0)
            step *= 2
        if f(lo) >= target:
            return lo
    else:
        lo, hi = x, x
        while hi < D_MAX and f(hi) < target:
            lo, hi = hi, min(hi + step, D_MAX)
            step *= 2
        if f(hi) < target:
            return hi
    while hi - lo > 1:                              # invariant: f(lo) < target <= f(hi)
        mid = (lo + hi) // 2
        if f(mid) >= target:
            hi = mid
        else:
            lo = mid
    return hi


def _nearest(f, target: int, x: int) -> int:
    if x > 0 and abs(f(x - 1) - target) < abs(f(x) - target):
        return x - 1
    return x


def inverse_compensation(pressure_pa: float, temp_degc: float,
                         c: Sequence[int] = DEFAULT_COEFFS) -> tuple[int, int]:
    """Raw (D1, D2) for which :func:`compensate` returns round(P) and round(100 T).

    TEMP is monotonic in D2 and P in D1 (SENS > 0). The continuous inverse (a quadratic below
    20 degC because of T2) gives a guess within a few counts; an integer search from it finds the
    smallest raw value that reaches the target (then the nearer neighbour when the exact value is
    not reachable). Values are clipped to 24 bits.
    """
    if not (math.isfinite(pressure_pa) and math.isfinite(temp_degc)):
        raise BridgeError('pressure_pa/temp_degc: must be finite')
    c1, c2, c3, c4, c5, c6 = (int(v) for v in c)
    t_target = int(round(temp_degc * 100.0))
    k = c6 / 2.0 ** 23
    if t_target >= 2000:
        dt_guess = (t_target - 2000) / k
    else:                                           # TEMP = 2000 + k dT - dT^2 / 2^31
        disc = k * k - 4.0 * (t_target - 2000) / 2.0 ** 31
        dt_guess = (k - np.sqrt(max(disc, 0.0))) * 2.0 ** 30
    key = (t_target, c1, c2, c3, c4, c5, c6)
    d2 = _D2_CACHE.get(key)
    if d2 is None:
        d2 = _smallest_reaching(lambda x: _temp_of_d2(x, c), t_target, int(dt_guess) + (c5 << 8))
        d2 = _nearest(lambda x: _temp_of_d2(x, c), t_target, d2)
        if len(_D2_CACHE) > 65536:
            _D2_CACHE.clear()
        _D2_CACHE[key] = d2
    p_target = int(round(pressure_pa))
    _, off, sens = temp_off_sens(d2, (c1, c2, c3, c4, c5, c6))
    if sens <= 0:
        raise BridgeError('coeffs: calibration gives a non-positive sensitivity at this temperature')
    # P >= target  <=>  (D1 SENS >> 21) >= (target << 15) + OFF  <=>  D1 >= ceil(A 2^21 / SENS)
    a = (p_target << 15) + off
    d1 = min(max(-((-a << 21) // sens), 0), D_MAX)
    if d1 > 0:                                      # the nearer of d1 - 1 and d1
        p_hi = (((d1 * sens) >> 21) - off) >> 15
        p_lo = ((((d1 - 1) * sens) >> 21) - off) >> 15
        if abs(p_lo - p_target) < abs(p_hi - p_target):
            d1 -= 1
    return d1, d2


class Ms5611:
    """MS5611 emulator usable on SPI (``spi_transfer``) and on I2C (``i2c_write``/``i2c_read``).

    Parameters
    ----------
    coeffs: C1..C6 calibration words (defaults: the datasheet example).
    word0: PROM word 0 (factory data). serial: 12-bit serial in word 7.
    """

    supported_spi_modes = (0, 3)
    max_spi_clock_hz = 20_000_000

    def __init__(self, coeffs: Sequence[int] = DEFAULT_COEFFS, word0: int = 0xFFFF, serial: int = 0,
                 address: int = 0x77) -> None:
        if address not in I2C_ADDRESSES:
            raise BridgeError(f'address: expected 0x76 or 0x77 (CSB pin), got {address:#x}')
        self.address = address
        self.prom = make_prom(coeffs, word0, serial)
        self.coeffs = tuple(int(v) for v in coeffs)
        self._samples = ScalarSeries(default=(101325.0, 25.0))
        self._busy_until_ns = 0
        self._pending: tuple[int, int] | None = None      # (done_ns, value)
        self._result: int | None = None
        self._reply = b''
        self._t_last_ns: int | None = None
        self.conversions = 0
        self._raw_memo: tuple[tuple[float, ...], tuple[int, ...], tuple[int, int]] | None = None

    def push_sample(self, t_ns: ArrayLike, pressure_pa: ArrayLike, temp_degc: ArrayLike) -> None:
        """Queue true (faulted) pressure [Pa] and temperature [degC] samples at ``t_ns``."""
        if is_scalar(t_ns) and is_scalar(pressure_pa) and is_scalar(temp_degc):
            self._samples.push_row(int(t_ns), (float(pressure_pa), float(temp_degc)),  # type: ignore[arg-type]
                                   'pressure_pa/temp_degc')
        else:
            self._samples.push(t_ns, [(pressure_pa, 1), (temp_degc, 1)], 'pressure_pa/temp_degc')

    # ------------------------------------------------------------------ command engine
    def command(self, cmd: int, t_ns: int) -> None:
        """Execute one command byte at ``t_ns`` (ignored while a reset is in progress)."""
        self._advance(t_ns)
        if t_ns < self._busy_until_ns:
            return
        if cmd == 0x1E:
            self._busy_until_ns = t_ns + RESET_TIME_NS
            self._pending = None
            self._result = None
            self._reply = b''
        elif 0xA0 <= cmd <= 0xAE and not cmd & 1:
            w = self.prom[(cmd - 0xA0) >> 1]
            self._reply = bytes([w >> 8, w & 0xFF])
        elif (cmd & 0xE0) == 0x40 and (cmd & 0x0F) in (0, 2, 4, 6, 8):
            osr = (cmd & 0x0F) >> 1
            value = self._convert(not cmd & 0x10, t_ns)
            self._pending = (t_ns + CONVERSION_TIME_NS[osr], value)
            self._result = None
            self.conversions += 1
        elif cmd == 0x00:
            self._reply = self._adc_read(t_ns)
        else:
            self._reply = b''

    def _adc_read(self, t_ns: int) -> bytes:
        if self._pending is not None:                   # read during a conversion: 0, result lost
            self._pending = None
            return bytes(3)
        value, self._result = self._result, None
        return bytes(3) if value is None else value.to_bytes(3, 'big')

    def _advance(self, t_ns: int) -> None:
        t_ns = int(t_ns)
        if self._t_last_ns is not None and t_ns < self._t_last_ns:
            raise BridgeError(f't_ns: time went backwards ({t_ns} < {self._t_last_ns})')
        self._t_last_ns = t_ns
        if self._pending is not None and t_ns >= self._pending[0]:
            self._result = self._pending[1]
            self._pending = None

    def _convert(self, d1: bool, t_ns: int) -> int:
        sample = self._samples.value_at(t_ns)
        memo = self._raw_memo                   # D1 and D2 of one sample (conversions outnumber samples)
        if memo is None or memo[0] != sample or memo[1] != self.coeffs:
            memo = self._raw_memo = (sample, self.coeffs, inverse_compensation(sample[0], sample[1], self.coeffs))
        raw1, raw2 = memo[2]
        return raw1 if d1 else raw2

    # ------------------------------------------------------------------ buses
    def spi_transfer(self, mosi: bytes, t_ns: int) -> bytes:
        """One CS frame: command byte, then clocks that shift out the reply (PROM 2, ADC 3 bytes)."""
        if not mosi:
            return b''
        cmd = mosi[0]
        self.command(cmd, t_ns)
        reply = self._reply if cmd == 0x00 or 0xA0 <= cmd <= 0xAE else b''
        self._reply = b''
        n = len(mosi) - 1
        return b'\x00' + (reply if len(reply) == n else (reply + bytes(n))[:n])

    def i2c_write(self, data: bytes, t_ns: int) -> int:
        """Command byte(s) after the address; every byte is ACKed (not while resetting)."""
        self._advance(t_ns)
        if t_ns < self._busy_until_ns:
            return 0
        for b in data:
            self.command(b, t_ns)
        return len(data)

    def i2c_read(self, n: int, t_ns: int) -> bytes:
        """Reply of the last PROM or ADC command (zeros past it)."""
        self._advance(t_ns)
        out = (self._reply + bytes(n))[:n]
        self._reply = b''
        return out
