"""PX4's u-blox receive side: the UBX frame checksum, the streaming frame parser and NAV-PVT decoding.

Frame: ``B5 62 class id len(u16 LE) payload CK_A CK_B``, 8-bit Fletcher checksum over class..payload;
a frame whose checksum fails is counted and dropped (PX4's ``GPSDriverUBX`` does the same).
:class:`Px4UbxGpsDriver` is the driver over a UART: it takes the bytes the host UART decoded and
returns the newest NAV-PVT of them (None when the bytes held none: a lost or corrupted frame).
The encoders of these frames are the chip emulator's (hil_adapter_bridge.chips.ubx).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

from hil_drivers.errors import DriverError
from hil_drivers.loop import DriverCounters

__all__ = ["SYNC", "NavPvt", "Px4UbxGpsDriver", "UbxParser", "decode_nav_pvt", "ubx_checksum"]

SYNC = b'\xb5\x62'
NAV_PVT = (0x01, 0x07)
NAV_PVT_LEN = 92


def ubx_checksum(body: bytes) -> bytes:
    """8-bit Fletcher checksum (CK_A, CK_B) over class, id, length and payload."""
    a = np.cumsum(np.frombuffer(body, dtype=np.uint8), dtype=np.int64)
    return bytes([int(a[-1]) & 0xFF, int(a.sum()) & 0xFF]) if len(body) else b'\x00\x00'


class UbxParser:
    """Streaming parser: ``feed(bytes)`` returns completed (class, id, payload) tuples.

    Frames with a bad checksum are counted in ``bad_checksum`` and dropped. Bytes outside UBX frames
    are returned by ``take_other()`` (the NMEA parser reads them).
    """

    MAX_LEN = 4096

    def __init__(self) -> None:
        self._buf = bytearray()
        self._other = bytearray()
        self.bad_checksum = 0

    def feed(self, data: bytes) -> list[tuple[int, int, bytes]]:
        self._buf += data
        out: list[tuple[int, int, bytes]] = []
        while True:
            i = self._buf.find(SYNC)
            if i < 0:
                keep = 1 if self._buf.endswith(b'\xb5') else 0
                self._other += self._buf[:len(self._buf) - keep]
                del self._buf[:len(self._buf) - keep]
                return out
            self._other += self._buf[:i]
            del self._buf[:i]
            if len(self._buf) < 6:
                return out
            n = self._buf[4] | (self._buf[5] << 8)
            if n > self.MAX_LEN:
                self._other += self._buf[:1]
                del self._buf[:1]
                continue
            if len(self._buf) < 8 + n:
                return out
            frame = bytes(self._buf[:8 + n])
            del self._buf[:8 + n]
            if ubx_checksum(frame[2:6 + n]) != frame[6 + n:]:
                self.bad_checksum += 1
                continue
            out.append((frame[2], frame[3], frame[6:6 + n]))

    def take_other(self) -> bytes:
        b = bytes(self._other)
        self._other.clear()
        return b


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
    if len(payload) != NAV_PVT_LEN:
        raise DriverError(f"NAV-PVT payload length {len(payload)} not allowed (allowed: {NAV_PVT_LEN})")
    itow = struct.unpack_from("<I", payload, 0)[0]
    fix, flags, _, num_sv = struct.unpack_from("<BBBB", payload, 20)
    lon, lat, height, hmsl = struct.unpack_from("<iiii", payload, 24)
    h_acc, v_acc = struct.unpack_from("<II", payload, 40)
    vn, ve, vd = struct.unpack_from("<iii", payload, 48)
    s_acc = struct.unpack_from("<I", payload, 68)[0]
    return NavPvt(itow, fix, bool(flags & 0x01), num_sv, lat * 1e-7, lon * 1e-7, height * 1e-3, hmsl * 1e-3,
                  h_acc * 1e-3, v_acc * 1e-3, (vn * 1e-3, ve * 1e-3, vd * 1e-3), s_acc * 1e-3)


@dataclass
class Px4UbxGpsDriver:
    """The receive loop of PX4's u-blox driver: bytes in, the newest NAV-PVT out (see the module doc)."""

    parser: UbxParser = field(default_factory=UbxParser)
    counters: DriverCounters = field(default_factory=DriverCounters)

    def read(self, data: bytes) -> NavPvt | None:
        """The newest NAV-PVT of ``data`` (one read of the port), None when it held none; every read
        with bytes is one cycle, a failed checksum a CRC error, a cycle without NAV-PVT a ``no_data``
        (a read that found no bytes is no cycle: the receiver had not sent yet)."""
        if not data:
            return None
        before = self.parser.bad_checksum
        msgs = self.parser.feed(data)
        self.parser.take_other()
        self.counters.cycles += 1
        self.counters.crc_errors += self.parser.bad_checksum - before
        pvt = None
        for cls, mid, payload in msgs:
            if (cls, mid) == NAV_PVT and len(payload) == NAV_PVT_LEN:
                pvt = decode_nav_pvt(payload)
        if pvt is None:
            self.counters.no_data += 1
        return pvt
