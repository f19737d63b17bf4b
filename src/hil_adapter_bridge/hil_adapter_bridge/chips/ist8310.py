"""iSentek IST8310 3-axis magnetometer on I2C (7-bit address 0x0E): registers and conversions.

Design: a pure state machine driven by I2C transactions with explicit time. A write of CNTL1 =
0x01 starts one measurement; it completes ``conversion_time_ns`` later (set by AVGCNTL) and
latches the field sample at the start of the conversion into DATAX..Z, sets STAT1.DRDY (and DOR
when the previous result was never read). Reading any data register clears DRDY (at the end of
the read). CNTL2.SRST restores the reset values and clears itself. CNTL3 bits 6:4 select 16-bit
output per axis (1320 LSB/gauss, PX4); otherwise 14-bit output at 0.3 uT/LSB (ArduPilot).

Axes: the chip frame is +x forward, +y right, +z up (both drivers negate z). With PX4 board
rotation ``R`` (``body = R @ sensor_frd``) the registers hold ``diag(1, 1, -1) @ R.T @ body_frd``.
Full-scale range +-1600 uT on x/y and +-2500 uT on z (datasheet); values beyond saturate.

Temperature (TEMPL/H, not used by PX4 or ArduPilot): modelled as int16 little-endian,
``raw = (T - 25 degC) * 8`` -- an assumption documented in docs/chips.md, not a datasheet fact.
"""

from __future__ import annotations

import struct

import numpy as np
from numpy.typing import ArrayLike

from ..errors import BridgeError
from ._common import ScalarSeries, is_scalar, rotation_matrix

__all__ = ['Ist8310', 'I2C_ADDRESS', 'WAI_VALUE', 'LSB_PER_GAUSS_16BIT', 'UT_PER_LSB_14BIT']

I2C_ADDRESS = 0x0E
WAI_VALUE = 0x10
LSB_PER_GAUSS_16BIT = 1320.0
UT_PER_LSB_14BIT = 0.3
TEMP_LSB_PER_DEGC = 8.0
FSR_UT = np.array([1600.0, 1600.0, 2500.0])
_FSR_UT = tuple(FSR_UT.tolist())
_XYZ_LE = struct.Struct('<3h')
REG = {'WAI': 0x00, 'STAT1': 0x02, 'DATAXL': 0x03, 'DATAZH': 0x08, 'STAT2': 0x09, 'CNTL1': 0x0A,
       'CNTL2': 0x0B, 'STR': 0x0C, 'CNTL3': 0x0D, 'TEMPL': 0x1C, 'TEMPH': 0x1D, 'TCCNTL': 0x40,
       'AVGCNTL': 0x41, 'PDCNTL': 0x42}
_R = REG
_READ_ONLY = frozenset([0x00, 0x02, *range(0x03, 0x0A), 0x1C, 0x1D])
_CHIP_FROM_FRD = np.diag([1.0, 1.0, -1.0])
# Conversion time model: t = 0.45 ms + 0.347 ms x (number of averaged samples of the slowest
# channel), which gives the 6 ms of the 16x average (ODRmax 166 Hz) PX4 relies on.
CONV_BASE_NS = 450_000
CONV_PER_SAMPLE_NS = 347_000


class Ist8310:
    """IST8310 emulator: ``i2c_write(data, t_ns)`` / ``i2c_read(n, t_ns)`` after the address phase."""

    address = I2C_ADDRESS

    def __init__(self, rotation: int | ArrayLike = 0) -> None:
        self._m_chip_from_body = _CHIP_FROM_FRD @ rotation_matrix(rotation).T
        self._samples = ScalarSeries(default=(0.0, 0.0, 0.0, 25.0))
        self._ptr = 0
        self._t_last_ns: int | None = None
        self.reset()

    def reset(self) -> None:
        """Power-on reset / CNTL2.SRST: reset values, no conversion pending, pointer at 0."""
        self.regs = bytearray(256)
        self.regs[_R['WAI']] = WAI_VALUE
        self.regs[_R['PDCNTL']] = 0x40
        self._conv_done_ns: int | None = None
        self._conv_start_ns = 0

    # ------------------------------------------------------------------ samples
    def push_sample(self, t_ns: ArrayLike, mag_frd_t: ArrayLike, temp_degc: ArrayLike = 25.0) -> None:
        """Queue field samples in the sensor body frame FRD [tesla], (3,) or (N, 3) at ``t_ns``."""
        m = np.asarray(mag_frd_t, dtype=np.float64)
        if m.shape == (3,) and is_scalar(t_ns) and is_scalar(temp_degc):
            x, y, z = m.tolist()
            self._samples.push_row(int(t_ns), (x, y, z, float(temp_degc)),  # type: ignore[arg-type]
                                   'mag_frd_t/temp_degc')
        else:
            self._samples.push(t_ns, [(m, 3), (temp_degc, 1)], 'mag_frd_t/temp_degc')

    @property
    def conversion_time_ns(self) -> int:
        avg = self.regs[_R['AVGCNTL']]
        n = max(1 << min(avg & 0x07, 4), 1 << min((avg >> 3) & 0x07, 4))
        return CONV_BASE_NS + CONV_PER_SAMPLE_NS * n

    def lsb_per_ut(self) -> np.ndarray:
        """(3,) output scale per axis [LSB/uT] from CNTL3 bits 4 (x), 5 (y), 6 (z)."""
        return np.array(self._lsb_per_ut())

    def _lsb_per_ut(self) -> tuple[float, float, float]:
        c3 = self.regs[_R['CNTL3']]
        bit16, bit14 = LSB_PER_GAUSS_16BIT / 100.0, 1.0 / UT_PER_LSB_14BIT
        return (bit16 if c3 & 0x10 else bit14, bit16 if c3 & 0x20 else bit14, bit16 if c3 & 0x40 else bit14)

    # ------------------------------------------------------------------ bus interface
    def i2c_write(self, data: bytes, t_ns: int) -> int:
        """Bytes after the address (register pointer, then values). Returns the count ACKed."""
        self._advance(t_ns)
        if not data:
            return 0
        self._ptr = data[0]
        for v in data[1:]:
            self._write(self._ptr, v, int(t_ns))
            self._ptr = (self._ptr + 1) & 0xFF
        return len(data)

    def i2c_read(self, n: int, t_ns: int) -> bytes:
        """``n`` bytes from the register pointer (auto-increment); data reads clear DRDY."""
        self._advance(t_ns)
        start = self._ptr
        regs = self.regs
        if start + n <= 256:
            out = bytes(regs[start:start + n])
        else:                                            # the pointer wraps 0xFF -> 0x00
            out = bytes(regs[(start + i) & 0xFF] for i in range(n))
        self._ptr = (start + n) & 0xFF
        if any((reg - start) & 0xFF < n for reg in range(0x03, 0x09)):
            regs[_R['STAT1']] &= ~0x03 & 0xFF
        return out

    # ------------------------------------------------------------------ internals
    def _advance(self, t_ns: int) -> None:
        t_ns = int(t_ns)
        if self._t_last_ns is not None and t_ns < self._t_last_ns:
            raise BridgeError(f't_ns: time went backwards ({t_ns} < {self._t_last_ns})')
        self._t_last_ns = t_ns
        if self._conv_done_ns is not None and t_ns >= self._conv_done_ns:
            self._finish_conversion()

    def _finish_conversion(self) -> None:
        t = self._conv_start_ns
        v = self._samples.value_at(t)
        temp = v[3]
        chip_ut = (self._m_chip_from_body @ np.array(v[:3]) * 1e6).tolist()
        raw = []
        for x, fsr, lsb in zip(chip_ut, _FSR_UT, self._lsb_per_ut(), strict=True):
            x = min(max(x, -fsr), fsr)                   # the axis full-scale range, then int16
            raw.append(min(max(round(x * lsb), -32768), 32767))
        self.regs[0x03:0x09] = _XYZ_LE.pack(*raw)
        t_raw = int(min(max(round((temp - 25.0) * TEMP_LSB_PER_DEGC), -32768), 32767))
        self.regs[0x1C:0x1E] = t_raw.to_bytes(2, 'little', signed=True)
        stat = self.regs[_R['STAT1']]
        self.regs[_R['STAT1']] = (stat | 0x01) | (0x02 if stat & 0x01 else 0)
        self.regs[_R['CNTL1']] = 0x00                    # single mode returns to stand-by
        self._conv_done_ns = None

    def _write(self, reg: int, value: int, t_ns: int) -> None:
        if reg in _READ_ONLY:
            return
        if reg == _R['CNTL2']:
            if value & 0x01:
                self.reset()
            else:
                self.regs[reg] = value & 0xFE
            return
        self.regs[reg] = value
        if reg == _R['CNTL1'] and (value & 0x0F) == 0x01:
            self._conv_start_ns = t_ns
            self._conv_done_ns = t_ns + self.conversion_time_ns
