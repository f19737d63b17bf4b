"""PX4's sensor drivers, replayed over the chip emulators, so bus faults reach HIL_SENSOR as in flight.

HIL_SENSOR carries values, not bytes. To let a communication fault (FPGA paper eq. 23-25, 27) reach
PX4 the way it would on the real board, each value takes the real way: into the chip emulator as a
physical sample (hil_adapter_bridge.chips), out through the bus transfers PX4's driver makes (same
commands, lengths and cadence), with the chip's communication faults applied to the bytes the chip
drives (MISO, SDA, TX), and back to a value with the arithmetic of PX4's driver (scales, axis flips,
the checks that make it drop a sample or reset a chip). A flipped bit in a FIFO record, a broken
accel-duplicate pattern, a failed register read-back, a cleared DRDY bit, a bad PROM CRC or a bad
UBX checksum then has the consequence PX4's driver gives it.

Each driver runs its own loop on the sim-time grid ``k * period`` (``run_until(t_ns)``):

- ICM-20689 at every step and at least every 1250 us: FIFO count (``F2 00 00``), burst ``F4`` + 12 n bytes; count >= 512 or
  more than 32 records -> FIFO reset; gyro from every record, accel from every second record after
  the duplicate-pattern check; one configured register read back every 100 ms, a mismatch resets
  the chip (PX4 re-configures; no data for ``reset_downtime_ns``).
- IST8310 every 20 ms: read STAT1..DATAZH (7 bytes from 0x02); only a set DRDY counts; then
  CNTL1 = single measurement; register read-back as above.
- MS5611 (SPI) every 10 ms at OSR 1024: ADC read of the conversion started one cycle before, then
  the next conversion in a D2, D1, D1, D1 cycle; a zero ADC word is an error; PROM CRC4 checked at
  start (a bad CRC keeps the driver retrying).
- u-blox M8N: each solution as a NAV-PVT frame; a frame whose checksum fails is dropped.

Pure: chips, faults and time come in as arguments; nothing reads a clock.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from datetime import datetime

import numpy as np
from numpy.typing import NDArray

from hil_adapter_bridge.buses import I2cBus, SpiBus
from hil_adapter_bridge.chips import compensate, crc4
from hil_adapter_bridge.chips._common import rotation_matrix
from hil_adapter_bridge.chips.ubx import GnssSolution, ReceiverReport, UbxParser, nav_pvt, ubx_frame
from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link.commfaults import CommFaults

__all__ = ["ImuReading", "NavPvt", "Px4Icm20689Driver", "Px4Ist8310Driver", "Px4Ms5611Driver",
           "Px4UbxGps", "decode_nav_pvt"]

G_MPS2 = 9.80665
ACCEL_MPS2_PER_LSB = G_MPS2 / 2048.0  # PX4: CONSTANTS_ONE_G / 2048 at +-16 g
GYRO_RADPS_PER_LSB = math.radians(2000.0 / 32768.0)  # PX4: radians(2000 / 32768) at +-2000 dps
MAG_GAUSS_PER_LSB = 1.0 / 1320.0  # PX4 IST8310 16-bit mode
FIFO_SIZE = 512
FIFO_RECORD = 12  # FIFO_EN 0x78: accel xyz, gyro xyz, int16 big-endian
FIFO_MAX_SAMPLES = 32  # PX4: min(512 / 12, sensor_gyro_fifo.x length)
_FLIP_YZ = np.array([1, -1, -1])  # chip +x fwd +y left +z up -> FRD (PX4 negates y and z)
_FLIP_Z = np.array([1, 1, -1])  # IST8310 +z up -> FRD

# PX4's ICM-20689 register configuration (register, value), checked one per 100 ms.
ICM_CONFIG = ((0x6B, 0x01), (0x1A, 0x47), (0x1B, 0x18), (0x1C, 0x18), (0x1D, 0x08), (0x23, 0x78),
              (0x37, 0x80), (0x38, 0x01), (0x6A, 0x50))
IST_CONFIG = ((0x41, 0x24), (0x42, 0xC0), (0x0D, 0x70))


@dataclass
class DriverCounters:
    """PX4-style perf counters of one emulated driver."""

    cycles: int = 0
    bad_transfer: int = 0
    bad_register: int = 0
    resets: int = 0
    fifo_empty: int = 0
    fifo_overflow: int = 0
    no_data: int = 0  # mag: DRDY not set; baro: ADC word 0
    crc_errors: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class _Loop:
    """A driver loop on the absolute grid ``k * period_ns``."""

    def __init__(self, period_ns: int, t0_ns: int) -> None:
        if period_ns <= 0:
            raise BridgeError(f"period_ns: {period_ns} not allowed (allowed: > 0 ns)")
        self.period_ns = int(period_ns)
        self.next_ns = (int(t0_ns) // self.period_ns + 1) * self.period_ns
        self.counters = DriverCounters()
        self._down_until_ns = -1

    def _due(self, t_ns: int) -> list[int]:
        out = []
        while self.next_ns <= t_ns:
            out.append(self.next_ns)
            self.next_ns += self.period_ns
        return out


@dataclass
class ImuReading:
    """Decoded FIFO content of one or more driver cycles, body FRD."""

    gyro_frd_radps: NDArray[np.float64]  # (N, 3)
    accel_frd_mps2: NDArray[np.float64]  # (M, 3)

    def mean(self) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
        g = self.gyro_frd_radps.mean(axis=0) if len(self.gyro_frd_radps) else None
        a = self.accel_frd_mps2.mean(axis=0) if len(self.accel_frd_mps2) else None
        return g, a


class Px4Icm20689Driver(_Loop):
    """PX4's ICM-20689 SPI driver loop over an :class:`Icm20689` emulator (see module docstring)."""

    def __init__(self, bus: SpiBus, cs: int, t0_ns: int, *, rotation: int = 0, period_ns: int = 1_250_000,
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
        return ImuReading(np.vstack(gyro) if gyro else np.zeros((0, 3)),
                          np.vstack(accel) if accel else np.zeros((0, 3)))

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
        acc_bytes = np.frombuffer(burst, dtype=np.uint8).reshape(samples, FIFO_RECORD)[:, :6]
        first = 1
        if samples >= 4:
            if np.array_equal(acc_bytes[0], acc_bytes[1]) and np.array_equal(acc_bytes[2], acc_bytes[3]):
                first = 1
            elif np.array_equal(acc_bytes[1], acc_bytes[2]):
                first = 0
            else:
                self.counters.bad_transfer += 1  # PX4 still publishes, then reports the failure
        accel = (raw[first::2, 0:3] * _FLIP_YZ) @ self._rot.T * ACCEL_MPS2_PER_LSB
        return [gyro], [accel]


class Px4Ist8310Driver(_Loop):
    """PX4's IST8310 I2C driver loop over an :class:`Ist8310` emulator."""

    def __init__(self, bus: I2cBus, address: int, t0_ns: int, *, rotation: int = 0, period_ns: int = 20_000_000,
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


class Px4Ms5611Driver(_Loop):
    """PX4's MS5611 SPI driver loop over an :class:`Ms5611` emulator (OSR 1024)."""

    CMD_D1, CMD_D2, CMD_RESET, CMD_ADC = 0x44, 0x54, 0x1E, 0x00

    def __init__(self, bus: SpiBus, cs: int, t0_ns: int, *, period_ns: int = 10_000_000) -> None:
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


@dataclass(frozen=True)
class NavPvt:
    """The NAV-PVT fields PX4's u-blox driver uses, in SI units."""

    itow_ms: int
    fix_type: int
    gnss_fix_ok: bool
    num_sv: int
    lat_deg: float
    lon_deg: float
    height_m: float
    hmsl_m: float
    h_acc_m: float
    v_acc_m: float
    vel_ned_mps: tuple[float, float, float]
    s_acc_mps: float


def decode_nav_pvt(payload: bytes) -> NavPvt:
    """NAV-PVT payload (92 bytes, offsets of the M8 protocol) -> NavPvt."""
    if len(payload) != 92:
        raise BridgeError(f"NAV-PVT payload length {len(payload)} not allowed (allowed: 92)")
    itow = struct.unpack_from("<I", payload, 0)[0]
    fix, flags, _, num_sv = struct.unpack_from("<BBBB", payload, 20)
    lon, lat, height, hmsl = struct.unpack_from("<iiii", payload, 24)
    h_acc, v_acc = struct.unpack_from("<II", payload, 40)
    vn, ve, vd = struct.unpack_from("<iii", payload, 48)
    s_acc = struct.unpack_from("<I", payload, 68)[0]
    return NavPvt(itow, fix, bool(flags & 0x01), num_sv, lat * 1e-7, lon * 1e-7, height * 1e-3, hmsl * 1e-3,
                  h_acc * 1e-3, v_acc * 1e-3, (vn * 1e-3, ve * 1e-3, vd * 1e-3), s_acc * 1e-3)


@dataclass
class Px4UbxGps:
    """A GNSS solution through the M8N's NAV-PVT bytes on TX, with the faults, and PX4's parser."""

    faults: CommFaults
    target: str
    utc_start: datetime
    parser: UbxParser = field(default_factory=UbxParser)
    counters: DriverCounters = field(default_factory=DriverCounters)
    receiver: ReceiverReport = field(default_factory=ReceiverReport)

    def decode(self, sol: GnssSolution) -> NavPvt | None:
        """The NAV-PVT PX4 would parse from this solution, or None when the frame was lost. An epoch
        without fix is encoded as the receiver reports it (``ubx.receiver_report``: fixType 0, last
        position, saturated accuracies), never with NaN."""
        sol = self.receiver.report(sol)
        frame = ubx_frame(0x01, 0x07, nav_pvt(sol, self.utc_start))
        wire = self.faults.apply(frame, self.target, sol.t_ns, "tx", bus="uart")
        before = self.parser.bad_checksum
        msgs = self.parser.feed(wire)
        self.parser.take_other()
        self.counters.cycles += 1
        self.counters.crc_errors += self.parser.bad_checksum - before
        pvt = None
        for cls, mid, payload in msgs:
            if (cls, mid) == (0x01, 0x07) and len(payload) == 92:
                pvt = decode_nav_pvt(payload)
        if pvt is None:
            self.counters.no_data += 1
        return pvt
