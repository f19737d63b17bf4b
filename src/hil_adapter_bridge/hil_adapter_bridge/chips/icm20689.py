"""TDK InvenSense ICM-20689 6-axis IMU on SPI: register file, sampling clock and FIFO.

Design: a pure state machine driven by SPI transactions with explicit time. Physical samples
(the faulted gyro/accel in the sensor body frame FRD, at 8 kHz / 4 kHz) are pushed in batches;
every transaction first advances the chip to its ``t_ns``: the sampling clock ticks on the
absolute grid ``k * sample_period`` and each tick takes the last pushed sample at or before it
(zero-order hold), updates the data registers, sets DATA_RDY and, when enabled, appends one FIFO
record in the layout FIFO_EN selects (accel 6, temp 2, gyro x/y/z 2 each, big-endian int16).

Axes: the chip's own frame is +x forward, +y left, +z up (PX4's invensense drivers flip y and z).
With PX4 board rotation ``R`` (``body = R @ sensor_frd``) the chip registers hold
``diag(1, -1, -1) @ R.T @ body_frd``.

Rates (datasheet register map, the subset drivers use): gyro 8 kHz when DLPF_CFG is 0 or 7 (or
FCHOICE_B != 0; the 32 kHz mode is modelled as 8 kHz), otherwise 1 kHz / (1 + SMPLRT_DIV); accel
4 kHz with ACCEL_FCHOICE_B, otherwise 1 kHz. FIFO records are written at the gyro sample rate;
the accel value of a record is the sample of the accel clock tick at or before it, so at 8/4 kHz
each accel value appears in exactly two consecutive records (the pattern PX4 checks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import BridgeError
from ._common import SampleStreams, ScalarSeries, rotation_matrix
from ._kernels import icm_sample_ticks, push_pair

__all__ = ['Icm20689', 'REG', 'WHO_AM_I_VALUE', 'TEMP_LSB_PER_DEGC', 'TEMP_OFFSET_DEGC', 'G_MPS2']

G_MPS2 = 9.80665
WHO_AM_I_VALUE = 0x98
TEMP_LSB_PER_DEGC = 326.8
TEMP_OFFSET_DEGC = 25.0
ACCEL_OFFSET_G_PER_LSB = 0.98e-3          # XA_OFFSET step (15-bit value in bits 15:1)
FIFO_EMPTY_READ_VALUE = 0xFF

REG = {
    'SELF_TEST_X_GYRO': 0x00, 'SELF_TEST_Y_GYRO': 0x01, 'SELF_TEST_Z_GYRO': 0x02,
    'SELF_TEST_X_ACCEL': 0x0D, 'SELF_TEST_Y_ACCEL': 0x0E, 'SELF_TEST_Z_ACCEL': 0x0F,
    'XG_OFFS_USRH': 0x13, 'SMPLRT_DIV': 0x19, 'CONFIG': 0x1A, 'GYRO_CONFIG': 0x1B,
    'ACCEL_CONFIG': 0x1C, 'ACCEL_CONFIG2': 0x1D, 'LP_MODE_CFG': 0x1E, 'FIFO_EN': 0x23,
    'FSYNC_INT': 0x36, 'INT_PIN_CFG': 0x37, 'INT_ENABLE': 0x38, 'INT_STATUS': 0x3A,
    'ACCEL_XOUT_H': 0x3B, 'TEMP_OUT_H': 0x41, 'GYRO_XOUT_H': 0x43, 'GYRO_ZOUT_L': 0x48,
    'SIGNAL_PATH_RESET': 0x68, 'ACCEL_INTEL_CTRL': 0x69, 'USER_CTRL': 0x6A, 'PWR_MGMT_1': 0x6B,
    'PWR_MGMT_2': 0x6C, 'FIFO_COUNTH': 0x72, 'FIFO_COUNTL': 0x73, 'FIFO_R_W': 0x74,
    'WHO_AM_I': 0x75, 'XA_OFFSET_H': 0x77, 'XA_OFFSET_L': 0x78, 'YA_OFFSET_H': 0x7A,
    'YA_OFFSET_L': 0x7B, 'ZA_OFFSET_H': 0x7D, 'ZA_OFFSET_L': 0x7E,
}
_R = REG
_READ_ONLY = frozenset([_R['INT_STATUS'], *range(0x3B, 0x49), _R['FIFO_COUNTH'], _R['FIFO_COUNTL'],
                        _R['WHO_AM_I']])
_ACCEL_OFFSET_REGS = ((0x77, 0x78), (0x7A, 0x7B), (0x7D, 0x7E))
_CHIP_FROM_FRD = np.diag([1.0, -1.0, -1.0])   # +x forward, +y left, +z up
_NO_COLS = np.zeros(0, dtype=np.int64)

_FIFO_R_W, _FIFO_COUNTH, _FIFO_COUNTL = _R['FIFO_R_W'], _R['FIFO_COUNTH'], _R['FIFO_COUNTL']
_INT_STATUS, _INT_PIN_CFG = _R['INT_STATUS'], _R['INT_PIN_CFG']
_EMPTY_READ = bytes([FIFO_EMPTY_READ_VALUE])

# INT_STATUS bits
DATA_RDY_INT = 0x01
FIFO_OFLOW_INT = 0x10


@dataclass(frozen=True)
class _Config:
    sleeping: bool
    period: int
    accel_period: int
    record_size: int
    fifo_on: bool
    stop_when_full: bool
    fifo_size: int
    cols: np.ndarray
    scale: np.ndarray          # (7, 3): gyro LSB matrix, accel LSB matrix, accel offset [LSB]
    ticks_to_fill_fifo: int    # records that can reach a full FIFO in stream mode: ceil(size / record) + 1


class Icm20689:
    """ICM-20689 register-level emulator (SPI, mode 0/3, bit 7 of the address byte = read).

    Parameters
    ----------
    rotation:
        PX4 board rotation id (0..15) or (3, 3) DCM with ``body = R @ sensor_frd``.
    factory_accel_offset:
        Signed 15-bit factory trims written to XA/YA/ZA_OFFSET at reset (bits 15:1). They read back
        unchanged; a driver that writes other values shifts the output by the difference
        (0.98 mg per step), as the silicon does.
    """

    supported_spi_modes = (0, 3)
    max_spi_clock_hz = 8_000_000

    def __init__(self, rotation: int | ArrayLike = 0,
                 factory_accel_offset: tuple[int, int, int] = (-1201, 532, 1907)) -> None:
        for v in factory_accel_offset:
            if not -16384 <= int(v) <= 16383:
                raise BridgeError('factory_accel_offset: each value must be a signed 15-bit integer '
                                  '(-16384..16383)')
        self._factory_offset = tuple(int(v) for v in factory_accel_offset)
        self._m_chip_from_body = _CHIP_FROM_FRD @ rotation_matrix(rotation).T
        self._samples = SampleStreams(2, 3)                 # gyro (stream 0), accel (stream 1) FRD
        self._temp = ScalarSeries(default=(TEMP_OFFSET_DEGC,))
        self._t_last_ns: int | None = None
        self._cols_cache: dict[int, np.ndarray] = {}
        self._data_regs = np.zeros(14, dtype=np.uint8)      # kernel output: ACCEL_XOUT_H..GYRO_ZOUT_L
        self._data_view = memoryview(self._data_regs)
        self._scratch = np.empty(4096 + 64, dtype=np.uint8)  # kernel output: new FIFO bytes (<= size + 2 records)
        self._scratch_view = memoryview(self._scratch)
        self.reset()

    # ------------------------------------------------------------------ public interface
    def reset(self) -> None:
        """Power-on / DEVICE_RESET: reset values, empty FIFO, sleep (PWR_MGMT_1 = 0x40)."""
        self.regs = bytearray(128)
        self.regs[_R['WHO_AM_I']] = WHO_AM_I_VALUE
        self.regs[_R['PWR_MGMT_1']] = 0x40
        for (hi, lo), v in zip(_ACCEL_OFFSET_REGS, self._factory_offset, strict=True):
            word = (v << 1) & 0xFFFF
            self.regs[hi], self.regs[lo] = word >> 8, word & 0xFF
        self.fifo = bytearray()
        self._cfg: _Config | None = None
        self.reset_count = getattr(self, 'reset_count', -1) + 1

    def push_samples(self, t_ns: int, gyro_frd_radps: ArrayLike, accel_frd_mps2: ArrayLike,
                     temp_degc: float, gyro_dt_ns: int = 125_000, accel_dt_ns: int = 250_000) -> None:
        """Queue physical samples (sensor body frame FRD, faulted) for the chip's ADCs.

        ``gyro_frd_radps`` (N, 3) at ``t_ns + i * gyro_dt_ns``; ``accel_frd_mps2`` (M, 3) at
        ``t_ns + j * accel_dt_ns`` (both series start at ``t_ns``, as in hil_msgs/ImuBatch);
        ``temp_degc`` the die temperature from ``t_ns`` on.
        """
        g = np.asarray(gyro_frd_radps, dtype=np.float64)
        a = np.asarray(accel_frd_mps2, dtype=np.float64)
        if g.ndim != 2 or g.shape[1] != 3 or a.ndim != 2 or a.shape[1] != 3:
            raise BridgeError(f'gyro_frd_radps/accel_frd_mps2: expected (N, 3) and (M, 3), got {g.shape}, {a.shape}')
        if gyro_dt_ns <= 0 or accel_dt_ns <= 0:
            raise BridgeError('gyro_dt_ns/accel_dt_ns: sample periods must be > 0 ns')
        t0 = int(t_ns)
        temp = float(temp_degc)
        if not math.isfinite(temp):
            raise BridgeError('temp_degc: samples must be finite')
        s = self._samples
        code = push_pair(s.t, s.v, s.bounds, t0, int(gyro_dt_ns), g, int(accel_dt_ns), a)
        if code == 3:                             # no room: grow, then queue
            s.grow(max(g.shape[0], a.shape[0]))
            code = push_pair(s.t, s.v, s.bounds, t0, int(gyro_dt_ns), g, int(accel_dt_ns), a)
        if code:                                  # nothing queued: the samples are unchanged
            raise BridgeError(f'{"gyro_frd_radps" if code == 1 else "accel_frd_mps2"}: samples must be finite')
        self._temp.push_scalar(t0, temp, 'temp_degc')

    def spi_transfer(self, mosi: bytes, t_ns: int) -> bytes:
        """One chip-select frame: ``mosi[0]`` is the address byte, the rest data. Returns MISO.

        Reads (bit 7 set) auto-increment, except that a burst reaching FIFO_R_W keeps popping the
        FIFO. Writes store with the register's side effects (reset, self-clearing bits).
        """
        if t_ns != self._t_last_ns:             # (at the same time the clock has nothing to do)
            self.advance(t_ns)
        n = len(mosi)
        if n == 0:
            return b''
        a0 = mosi[0]
        if a0 & 0x80:
            return self._read_burst(a0 & 0x7F, n - 1)
        addr = a0
        for i in range(1, n):
            reg = addr if addr == _R['FIFO_R_W'] else (addr + i - 1) & 0x7F
            self._write(reg, mosi[i])
        self._cfg = None
        return bytes(n)

    # ------------------------------------------------------------------ derived settings
    @property
    def sleeping(self) -> bool:
        return bool(self.regs[_R['PWR_MGMT_1']] & 0x40)

    @property
    def gyro_lsb_per_dps(self) -> float:
        return 32768.0 / (250.0 * (1 << ((self.regs[_R['GYRO_CONFIG']] >> 3) & 3)))

    @property
    def accel_lsb_per_g(self) -> float:
        return 32768.0 / (2.0 * (1 << ((self.regs[_R['ACCEL_CONFIG']] >> 3) & 3)))

    @property
    def sample_period_ns(self) -> int:
        """FIFO / data-register update period set by CONFIG, GYRO_CONFIG and SMPLRT_DIV."""
        dlpf = self.regs[_R['CONFIG']] & 0x07
        if (self.regs[_R['GYRO_CONFIG']] & 0x03) or dlpf in (0, 7):
            return 125_000
        return 1_000_000 * (1 + self.regs[_R['SMPLRT_DIV']])

    @property
    def accel_period_ns(self) -> int:
        return 250_000 if self.regs[_R['ACCEL_CONFIG2']] & 0x08 else 1_000_000

    @property
    def fifo_size(self) -> int:
        return 512 << ((self.regs[_R['ACCEL_CONFIG2']] >> 6) & 3)

    @property
    def fifo_record_size(self) -> int:
        en = self.regs[_R['FIFO_EN']]
        return 6 * bool(en & 0x08) + 2 * (bool(en & 0x80) + bool(en & 0x40) + bool(en & 0x20) + bool(en & 0x10))

    # ------------------------------------------------------------------ sampling clock
    def advance(self, t_ns: int) -> None:
        """Run the sampling clock up to ``t_ns`` (called by every transaction)."""
        t_ns = int(t_ns)
        last = self._t_last_ns
        self._t_last_ns = t_ns
        if last is None:
            return
        if t_ns < last:
            self._t_last_ns = last
            raise BridgeError(f't_ns: time went backwards ({t_ns} < {last})')
        cfg = self._cfg or self._derive()
        period = cfg.period
        k0, k1 = last // period + 1, t_ns // period
        if k1 < k0 or cfg.sleeping:
            return
        if cfg.fifo_on:
            fifo = self.fifo
            n_ticks = k1 - k0 + 1
            rec = cfg.record_size
            cap = cfg.fifo_size
            stop_when_full = cfg.stop_when_full
            need = -(-(cap - len(fifo)) // rec) if stop_when_full else cfg.ticks_to_fill_fifo
            n_eval = min(n_ticks, max(need, 1))
            k_start = k0 if stop_when_full else k1 - n_eval + 1
            data = self._run_ticks(k_start, n_eval, cfg, cfg.cols)
            if stop_when_full and k_start + n_eval - 1 != k1:
                self._run_ticks(k1, 1, cfg, _NO_COLS)     # the data registers follow the newest tick
            if len(fifo) + n_ticks * rec > cap:
                self.regs[_INT_STATUS] |= FIFO_OFLOW_INT
                if stop_when_full:
                    fifo += data[:cap - len(fifo)]
                else:
                    self.fifo = (fifo + data)[-cap:]
            else:
                fifo += data
        else:
            self._run_ticks(k1, 1, cfg, _NO_COLS)
        regs = self.regs
        regs[0x3B:0x49] = self._data_view
        regs[_INT_STATUS] |= DATA_RDY_INT

    def _derive(self) -> _Config:
        """Settings derived from the registers, cached until the next register write."""
        mg, ma, offs = self._scales()
        rec = self.fifo_record_size
        self._cfg = _Config(self.sleeping, self.sample_period_ns, self.accel_period_ns, rec,
                            bool(self.regs[_R['USER_CTRL']] & 0x40) and rec > 0,
                            bool(self.regs[_R['CONFIG']] & 0x40), self.fifo_size, self._fifo_cols(),
                            np.vstack([mg, ma, offs[None, :]]), -(-self.fifo_size // max(rec, 1)) + 1)
        return self._cfg

    def _fifo_cols(self) -> np.ndarray:
        en = self.regs[_R['FIFO_EN']]
        cols = self._cols_cache.get(en)
        if cols is None:
            c = [0, 1, 2] if en & 0x08 else []
            c += [3] if en & 0x80 else []
            c += [k for bit, k in ((0x40, 4), (0x20, 5), (0x10, 6)) if en & bit]
            cols = self._cols_cache[en] = np.array(c, dtype=np.int64)
        return cols

    def _run_ticks(self, k_start: int, n: int, cfg: _Config, cols: np.ndarray) -> memoryview:
        """Sample ``n`` ticks from ``k_start``: FIFO bytes of ``cols`` (a view of the scratch buffer,
        valid until the next call); the newest tick's data registers in ``_data_regs``."""
        period = cfg.period
        temp_degc = self._temp.value_at((k_start + n - 1) * period)[0]
        temp_raw = (temp_degc - TEMP_OFFSET_DEGC) * TEMP_LSB_PER_DEGC
        s = self._samples
        icm_sample_ticks(k_start, n, period, cfg.accel_period, s.t, s.v, s.bounds, cfg.scale, temp_raw, cols,
                         self._scratch, self._data_regs)
        return self._scratch_view[:n * len(cols) * 2]

    def _scales(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(gyro LSB matrix, accel LSB matrix, accel offset [LSB] (3,)) for the current settings."""
        key = (self.regs[_R['GYRO_CONFIG']] & 0x18, self.regs[_R['ACCEL_CONFIG']] & 0x18,
               bytes(self.regs[0x77:0x7F]))
        if key != getattr(self, '_scale_key', None):
            self._scale_key = key
            m = self._m_chip_from_body
            self._m_gyro = (m * (np.degrees(1.0) * self.gyro_lsb_per_dps)).T.copy()
            self._m_accel = (m * (self.accel_lsb_per_g / G_MPS2)).T.copy()
            offs = []
            for (hi, lo), f in zip(_ACCEL_OFFSET_REGS, self._factory_offset, strict=True):
                word = (self.regs[hi] << 8) | self.regs[lo]
                word = word - 0x10000 if word & 0x8000 else word
                offs.append((word >> 1) - f)
            self._offs_lsb = np.array(offs) * ACCEL_OFFSET_G_PER_LSB * self.accel_lsb_per_g
        return self._m_gyro, self._m_accel, self._offs_lsb

    # ------------------------------------------------------------------ register access
    def _read_burst(self, addr: int, n: int) -> bytes:
        """MISO of a read frame: the dummy byte, then ``n`` bytes from ``addr`` (auto-increment
        wrapping 0x7F -> 0x00) until the burst reaches FIFO_R_W, which pops the FIFO for the rest."""
        fifo = self.fifo
        regs = self.regs
        if addr == _FIFO_R_W:
            n_regs = 0
            head = b'\x00'
        else:
            n_regs = min(n, (_FIFO_R_W - addr) & 0x7F)          # register bytes before FIFO_R_W
            end = addr + n_regs
            if end <= 0x80:
                seg = regs[addr:end]
                if end > _FIFO_COUNTH and addr <= _FIFO_COUNTL:   # FIFO_COUNTH/L in the window
                    count = len(fifo)
                    if addr <= _FIFO_COUNTH:
                        seg[_FIFO_COUNTH - addr] = (count >> 8) & 0xFF
                    if end > _FIFO_COUNTL:
                        seg[_FIFO_COUNTL - addr] = count & 0xFF
            else:                                               # the window wraps 0x7F -> 0x00
                count = len(fifo)
                image = bytearray(regs)
                image[_FIFO_COUNTH], image[_FIFO_COUNTL] = (count >> 8) & 0xFF, count & 0xFF
                seg = (image + image)[addr:end]
            head = b'\x00' + seg
            if (_INT_STATUS - addr) & 0x7F < n_regs:
                regs[_INT_STATUS] = 0                           # INT_STATUS clears when read
        if n and regs[_INT_PIN_CFG] & 0x10:
            regs[_INT_STATUS] = 0                               # INT_RD_CLEAR: any read clears it
        k = n - n_regs
        if k <= 0:
            return head
        popped = fifo[:k]
        del fifo[:k]
        if len(popped) < k:
            popped += _EMPTY_READ * (k - len(popped))
        return head + popped

    def _write(self, reg: int, value: int) -> None:
        if reg in _READ_ONLY:
            return
        if reg == _R['FIFO_R_W']:
            return                                # host writes to the FIFO are not modelled
        if reg == _R['PWR_MGMT_1'] and value & 0x80:
            self.reset()
            return
        if reg == _R['SIGNAL_PATH_RESET']:
            if value & 0x07:
                self.regs[0x3B:0x49] = bytes(14)
            self.regs[reg] = value & ~0x07 & 0xFF
            return
        if reg == _R['USER_CTRL']:
            if value & 0x04:
                self.fifo.clear()
                self.regs[_R['INT_STATUS']] &= ~FIFO_OFLOW_INT & 0xFF
            if value & 0x01:
                self.regs[0x3B:0x49] = bytes(14)
            self.regs[reg] = value & ~0x0D & 0xFF
            return
        self.regs[reg] = value & 0xFF
